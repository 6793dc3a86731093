/* avm: command-line entry point; dispatches to the sub-commands. */
#include <stdio.h>
#include <string.h>

#include "avm_cli.h"

typedef struct AvmCommand {
  const char* name;
  AvmCommandFn run;
  const char* summary;
} AvmCommand;

static const AvmCommand commands[] = {
    {"template", avm_cmd_template, "generate the structured quad template (.vtp)"},
    {"synth", avm_cmd_synth, "generate a synthetic cohort (surfaces, curves, landmarks, CT)"},
    {"demo", avm_cmd_demo, "run the main job end to end on a generated case"},
    {"surfaces", avm_cmd_surfaces, "the four fit surfaces from a segmentation (label map or Slicer .seg.nrrd)"},
    {"fit", avm_cmd_fit, "fit the quad template onto a case (Algorithm 1)"},
    {"info", avm_cmd_info, "describe a mesh, surface, volume or markups file"},
    {"evaluate", avm_cmd_evaluate, "APPD, Chamfer, Hausdorff, landmark errors and quality of a quad mesh"},
    {"export", avm_cmd_export, "shell or solid FE mesh as Abaqus .inp, FEBio .feb or .vtu"},
    {"measure", avm_cmd_measure, "clinical valve measurements (annulus, sinus, STJ, heights) of a mesh"},
    {"infer", avm_cmd_infer, "predict the quad mesh from a CT with the networks (localiser + UNet-Disp)"},
    {"batch", avm_cmd_batch, "a cohort through fit/infer/evaluate/export (local workers or Slurm), report"},
    {"batch-case", avm_cmd_batch_case, "one case of avm batch (what its workers and Slurm tasks run)"},
};

static void print_usage(FILE* out) {
  fprintf(out, "usage: avm <command> [options]    (avm <command> --help for details)\n\ncommands:\n");
  for (size_t i = 0; i < sizeof commands / sizeof commands[0]; ++i)
    fprintf(out, "  %-10s %s\n", commands[i].name, commands[i].summary);
  fprintf(out, "\nAorticValveMesher %s. Coordinates are patient LPS millimetres.\n", avm_version_string());
}

int main(int argc, char** argv) {
  if (argc < 2 || strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
    print_usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? AVM_EXIT_USAGE : AVM_EXIT_OK;
  }
  if (strcmp(argv[1], "--version") == 0) {
    printf("avm %s\n", avm_version_string());
    return AVM_EXIT_OK;
  }
  for (size_t i = 0; i < sizeof commands / sizeof commands[0]; ++i)
    if (strcmp(argv[1], commands[i].name) == 0) return commands[i].run(argc - 1, argv + 1);
  fprintf(stderr, "avm: error: unknown command '%s'\n", argv[1]);
  print_usage(stderr);
  return AVM_EXIT_USAGE;
}
