// Runs avm_fit_run in a worker thread and prepares, off the GUI thread, everything the live view
// draws. The worker reads the target surfaces itself (no file I/O on the GUI thread), and when
// the GUI has taken the previous frame, a progress callback builds the next one: new vtkPoints
// with the current node positions (float) and the mesh's intersection lines with the three
// slice planes (vtkCutter on the worker's own copy of the quads). The GUI swaps these in by
// pointer (the points into its mesh, whose quads and colours stay, so only the vertex buffer is
// uploaded again) and only renders. After a successful fit the worker also evaluates
// the result against the targets (the metrics table), so the end of a fit costs the GUI thread
// no solver-side work either. Cancel is an atomic flag the next callback returns.
#pragma once

#include <avm/avm_plugin.h>

#include "AnnotationModel.h"

#include <QElapsedTimer>
#include <QObject>
#include <QString>

#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>

#include <array>
#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace avm {

// A slice plane (LPS origin and unit normal) the worker cuts the mesh with.
struct CutPlane {
  std::array<double, 3> origin{{0, 0, 0}}, normal{{0, 0, 1}};
  bool operator==(const CutPlane& o) const { return origin == o.origin && normal == o.normal; }
};

// One prepared live-fit frame: ready to render.
struct FitFrame {
  int stage = 0;
  QString stageName;
  int iteration = 0;
  double fraction = 0.0;
  double cost = 0.0;
  double meanDistance = -1.0;
  vtkSmartPointer<vtkPoints> points;                     // this frame's node positions (float)
  std::array<vtkSmartPointer<vtkPolyData>, 3> cuts;      // its lines on the slice planes
  std::array<CutPlane, 3> planes;                        // the planes those lines lie in
  double prepareMs = 0.0;                                // worker time spent building it
};

// What the worker needs to build the targets (a snapshot of the GUI's annotations).
struct FitInput {
  std::array<std::string, AVM_COMPONENT_COUNT> surfacePaths;
  std::array<std::vector<double>, AVM_FIT_CURVE_COUNT> curves;  // xyz triples per curve
  std::array<bool, AVM_FIT_CURVE_COUNT> closed{};
  std::map<std::string, std::array<double, 3>> landmarks;
  std::string source;
};

class FitWorker : public QObject {
  Q_OBJECT
 public:
  // Takes ownership of templ (the mesh to deform). topology: the template as vtkPolyData (quads,
  // ComponentId cell data); the worker keeps its own copy.
  FitWorker(const AvmPluginApi* api, AvmQuadMesh* templ, vtkPolyData* topology, FitInput input,
            const std::array<CutPlane, 3>& planes);
  ~FitWorker() override;
  void requestCancel() {
    cancelClock_.start();
    cancel_.store(true);
  }
  // Milliseconds from requestCancel() to the progress callback that returned "stop" (-1: none yet).
  double cancelAckMs() const { return cancelAckNs_.load() / 1e6; }
  // The slice planes moved: later frames are cut with these.
  void setPlanes(const std::array<CutPlane, 3>& planes);
  // Move the newest prepared frame into *frame if one is waiting (then the worker prepares the next).
  bool takeFrame(FitFrame* frame);
  // After finished(): the fitted (or, after Cancel, the last consistent) mesh; caller owns it.
  AvmQuadMesh* takeResult();
  // After finished() with AVM_OK: the evaluation of the result against the targets.
  bool evaluation(AvmEvaluation* out) const;
  // The result's valve measurements (avm_measure.h), taken in the worker after a successful fit:
  // false when none were taken; else *status (and *message when it is not AVM_OK).
  bool measures(AvmStatus* status, AvmValveMeasures* out, QString* message) const;
  // The result's check against the FE-surface and placement guarantees (avm_fit_quality_targets),
  // made in the worker after a successful fit: false when none was made.
  bool quality(AvmFitQuality* out) const {
    if (!haveQuality_) return false;
    *out = quality_;
    return true;
  }
  int callbackCount() const { return callbacks_.load(); }
  int framesPrepared() const { return framesPrepared_.load(); }
  double maxPrepareMs() const { return maxPrepareMs_.load(); }

 public slots:
  void run();

 signals:
  void frameReady();
  void finished(int status, const QString& message);

 private:
  static int onProgress(void* self, const AvmFitProgress* progress);
  AvmFitTargets* buildTargets(AvmContext* ctx, QString* message);
  void prepare(const AvmFitProgress* p, const double* xyz, size_t n);

  const AvmPluginApi* api_;
  AvmQuadMesh* templ_;
  vtkSmartPointer<vtkPolyData> topology_;  // the worker's own copy: quads, cut here each frame
  FitInput input_;
  AvmQuadMesh* result_ = nullptr;
  AvmEvaluation eval_{};
  bool haveEval_ = false;
  AvmValveMeasures measures_{};
  AvmStatus measureStatus_ = AVM_OK;
  QString measureMessage_;
  bool haveMeasures_ = false;
  AvmFitQuality quality_{};
  bool haveQuality_ = false;
  std::mutex mutex_;        // guards ready_, haveReady_, planes_
  FitFrame ready_;
  bool haveReady_ = false;
  std::array<CutPlane, 3> planes_;
  std::atomic<bool> cancel_{false};
  std::atomic<int> callbacks_{0};
  std::atomic<int> framesPrepared_{0};
  std::atomic<double> maxPrepareMs_{0.0};
  QElapsedTimer cancelClock_;
  std::atomic<long long> cancelAckNs_{-1000000};
};

}  // namespace avm
