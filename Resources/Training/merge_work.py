#!/usr/bin/python3
"""One training work dir from several prepare_data.py work dirs (e.g. both valve families), by symlinks.

  /usr/bin/python3 Resources/Training/merge_work.py --out MIX --work WORK1 --work WORK2:11 --work WORK3:12

Each --work DIR[:TAG] holds cohort/, gt/ and npy/ as prepare_data.py writes them. Without a tag a
case keeps its name; with TAG, case_NNNN becomes case_<TAG><NN> (NN: the index zero-padded to the
width of the cohort's largest index, at least 2 digits), so cohorts with overlapping numbering do not
collide. Each case keeps the split its npz records. Writes MIX/cohort/cohort.json with the merged
splits (train_localisers.py reads it). A name that is already taken is an error.
"""
import argparse, json, os, sys
import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--work", action="append", required=True, help="DIR or DIR:TAG")
    a = ap.parse_args()
    for sub in ("cohort", "gt", "npy"):
        os.makedirs(os.path.join(a.out, sub), exist_ok=True)
    splits, seen = {"train": [], "val": [], "test": []}, set()
    for spec in a.work:
        work, _, tag = spec.partition(":")
        work = os.path.abspath(work)
        cases = sorted(f[:-4] for f in os.listdir(os.path.join(work, "npy")) if f.startswith("case_") and f.endswith(".npz"))
        width = max(2, len(str(max((int(c.split("_")[1]) for c in cases), default=0))))
        for c in cases:
            name = "case_%s%0*d" % (tag, width, int(c.split("_")[1])) if tag else c
            if name in seen:
                sys.exit("merge_work.py: error: %s from %s is already taken (give the work dir a tag)" % (name, work))
            seen.add(name)
            for src, dst in ((os.path.join(work, "cohort", c), os.path.join(a.out, "cohort", name)),
                             (os.path.join(work, "gt", c + ".vtk"), os.path.join(a.out, "gt", name + ".vtk")),
                             (os.path.join(work, "npy", c + ".npz"), os.path.join(a.out, "npy", name + ".npz"))):
                if not os.path.lexists(dst):
                    os.symlink(src, dst)
            splits[str(np.load(os.path.join(work, "npy", c + ".npz"))["split"])].append(name)
    with open(os.path.join(a.out, "cohort", "cohort.json"), "w") as f:
        json.dump(dict(generator="merge_work.py", works=a.work, splits=splits), f, indent=1)
    print("merged: " + ", ".join("%s %d" % (k, len(v)) for k, v in splits.items()))


if __name__ == "__main__":
    main()
