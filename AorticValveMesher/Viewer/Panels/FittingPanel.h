// The Fitting panel: Algorithm 1 run live in a worker thread (FitWorker.h) with progress and
// Cancel, the live mesh drawn frame by frame, the result's colouring (component, distance,
// Verdict metrics) and its per-region metrics against the targets.
#pragma once

#include "FitWorker.h"
#include "ViewerScene.h"

#include <QElapsedTimer>
#include <QTimer>
#include <QWidget>

#include <array>
#include <vector>

class QCheckBox;
class QComboBox;
class QLabel;
class QProgressBar;
class QPushButton;
class QTableWidget;
class QThread;

namespace avm {

// What the last fit did (the numbers the GUI tests and the report use).
struct FitRunStats {
  int callbacks = 0;       // progress callbacks the solver made
  int framesDrawn = 0;     // frames the GUI applied and rendered
  int renders3d = 0;       // 3D render passes completed during the fit
  double maxStallMs = 0;   // longest gap between 10 ms heartbeat ticks during the fit
  double seconds = 0;      // wall time from Run to the finished signal
  double cancelLatencyMs = -1;  // Cancel click to finished signal (when cancelled)
  double cancelAckMs = -1;      // Cancel click to the solver's next progress callback (it returns "stop")
  double maxFrameMs = 0;        // longest single drawing step (the 3D view, or the three slice views)
  double meanFrameMs = 0;       // mean drawing time of a whole frame (3D + three slices)
  int framesPrepared = 0;       // frames the worker built (mesh + slice cuts) off the GUI thread
  double maxPrepareMs = 0;      // longest worker time building one frame
  std::vector<double> gapsMs;   // every heartbeat gap from Run to the last frame drawn
  double startMs = 0;           // GUI time spent in startFit (after the click)
  double finishMs = 0;          // GUI time spent taking the result (before its final redraw)
  std::array<double, 3> finalDrawMs{{0, 0, 0}};  // the final redraw's steps: 3D (mesh), 3D (full surfaces), slices
  std::array<double, 3> finalDrawCpuMs{{0, 0, 0}};  // the same steps' GUI-thread CPU time
  int status = -1;         // AvmStatus of avm_fit_run (-1: never ran)
  QString message;
};

class FittingPanel : public QWidget {
  Q_OBJECT
 public:
  FittingPanel(ViewerScene* scene, QWidget* parent = nullptr);
  ~FittingPanel() override;

  bool startFit();
  void cancelFit();
  // True from Run until the result has been drawn (the worker has finished and the final frame
  // is on screen).
  bool fitRunning() const { return thread_ != nullptr || finishing_; }
  const FitRunStats& lastFitStats() const { return stats_; }
  void setColorMode(const QString& mode);  // "component", "distance", or a Verdict metric name
  QTableWidget* metricsTable() const { return table_; }
  // The current mesh's check against the fit's FE-surface guarantees (avm_fit.h; after a fit
  // also the placement against its targets): shown in the panel, never silently.
  bool haveQuality() const { return haveQuality_; }
  const AvmFitQuality& lastQuality() const { return quality_; }
  QString qualityText() const;
  // Colour the mesh by failing quads (2: listed as the worst issues, 1: inverted or a corner
  // angle outside the bars by Verdict, 0: valid) or back by component.
  void setHighlightFailing(bool on);

 signals:
  void fitFinished(int status);
  // The fitted mesh's measurements, taken in the worker (status != AVM_OK: why says why).
  void measuresReady(int status, const AvmValveMeasures& m, const QString& why);
  // A cancelled or failed fit left a mesh: measure it where measurements are shown.
  void measureRequested();

 private:
  void onFrameReady();
  // One drawing step of a live-fit frame per event-loop turn: step 0 takes the newest frame and
  // renders the 3D view, step 1 the slice views (so the heartbeat and user input run between
  // them instead of waiting for all four).
  void frameStep();
  void onFitFinished(int status, const QString& message);
  void finishFitDrawing();
  void fillMetrics(const AvmEvaluation& ev);
  void applyFrameCuts(const FitFrame& f);
  void applyColorMode();
  void updateRunEnabled();
  void showQuality(const AvmFitQuality* q);

  ViewerScene* scene_;
  const AvmPluginApi* api_;
  QPushButton* runFit_ = nullptr;
  QPushButton* cancelFit_ = nullptr;
  QProgressBar* progress_ = nullptr;
  QLabel* fitStatus_ = nullptr;
  QComboBox* colorMode_ = nullptr;
  QTableWidget* table_ = nullptr;
  QLabel* qualityLabel_ = nullptr;
  QCheckBox* highlight_ = nullptr;
  AvmFitQuality quality_{};
  bool haveQuality_ = false;

  QThread* thread_ = nullptr;
  FitWorker* worker_ = nullptr;
  FitFrame frame_;
  int frameStep_ = -1;  // -1: no frame being drawn
  bool finishing_ = false;
  double frameMs_ = 0;  // drawing time of the frame in progress
  FitRunStats stats_;
  QTimer heartbeat_;
  QElapsedTimer beatClock_, fitClock_, cancelClock_;
  qint64 lastBeat_ = 0;
};

}  // namespace avm
