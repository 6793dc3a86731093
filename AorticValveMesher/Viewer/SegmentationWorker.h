// What `avm surfaces` does, in a worker thread for the viewer's Open segmentation...: read a
// label map (.nii.gz / .nrrd / .mha, labels by an AvmSegMap) or a Slicer .seg.nrrd (segments
// matched by name), extract the four surfaces the fit needs (avm_surfaces.h: wall tube,
// leaflet mid-surfaces, with the repairs counted in a report) and write them as wall.vtp,
// leaflet0.vtp .. leaflet2.vtp into an output folder (the fit's worker reads its targets from
// files). Progress is the library's callback (fraction and stage); Cancel is an atomic flag
// the next callback returns. Extraction takes seconds (5.7-10.5 s per `avm synth` case in
// Testing/Benchmarks/results/surfaces.md), which must not freeze the GUI.
#pragma once

#include <avm/avm_plugin.h>

#include <QObject>
#include <QString>

#include <array>
#include <atomic>
#include <mutex>
#include <string>
#include <vector>

namespace avm {

struct SegmentationRequest {
  QString path;            // the segmentation file
  QString outDir;          // where wall.vtp, leaflet0..2.vtp are written (created if missing)
  AvmSegMap map{};         // labels / segment names (avm_seg_map_default + the user's --map)
  int nPlanes = 0;         // the wall's cut planes (0: where the labelled root ends; 2: given)
  std::array<AvmCutPlane, 2> planes{};
  QString planesFrom;      // what the planes came from (the report)
};

// The wall's two cut planes from its rim curves (inflow, outflow; xyz triples), as `avm
// surfaces --cut-curves` makes them (avm_surfaces_cut_planes_from_rims). False when a curve
// spans no plane; the reason is not kept (the caller falls back to other planes).
bool cutPlanesFromRims(const AvmPluginApi* api, const std::vector<double>& inflow, const std::vector<double>& outflow,
                       std::array<AvmCutPlane, 2>* planes);

struct SegmentationResult {
  int status = -1;         // AvmStatus (-1: not run)
  QString message;         // when status != AVM_OK: names the file (and the label or segment)
  std::array<AvmSurface*, AVM_SEG_STRUCTURE_COUNT> surfaces{};  // taken with takeSurfaces()
  std::array<QString, AVM_SEG_STRUCTURE_COUNT> paths;   // the files written
  std::array<QString, AVM_SEG_STRUCTURE_COUNT> sources; // "label 3", "segment 'Cusp L' (...)"
  AvmSurfacesReport report{};
};

class SegmentationWorker : public QObject {
  Q_OBJECT
 public:
  SegmentationWorker(const AvmPluginApi* api, SegmentationRequest request);
  ~SegmentationWorker() override;
  void requestCancel() { cancel_.store(true); }
  // The newest progress (any thread).
  double fraction() const { return fraction_.load(); }
  QString stage() const;
  // After finished(): the result; the surfaces move to the caller (the worker keeps none).
  SegmentationResult takeResult();

 public slots:
  void run();

 signals:
  void progressed();  // queued to the GUI; the GUI reads fraction() / stage()
  void finished();

 private:
  static int onProgress(void* self, double fraction, const char* stage);

  const AvmPluginApi* api_;
  SegmentationRequest request_;
  SegmentationResult result_;
  std::atomic<bool> cancel_{false};
  std::atomic<double> fraction_{0.0};
  mutable std::mutex mutex_;  // guards stage_
  std::string stage_;
};

}  // namespace avm
