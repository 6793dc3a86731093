// The avm-viewer main window, laid out like 3D Slicer: a module panel (Inputs, Annotation,
// Fitting, Inference, Export) beside a 3D view and axial / coronal / sagittal slice views.
// All logic goes through the plugin table of the run-time loaded module.
#pragma once

#include <avm/avm_plugin.h>

#include "AnnotationModel.h"
#include "FeExportWorker.h"
#include "FitWorker.h"
#include "VtkView.h"

#include <QElapsedTimer>
#include <QMainWindow>
#include <QPointer>
#include <QThread>
#include <QTimer>

#include <vtkSmartPointer.h>
#include <vtkActor.h>
#include <vtkPolyData.h>
#include <vtkRenderer.h>

#include <array>
#include <memory>
#include <vector>

class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QMessageBox;
class QProgressBar;
class QPushButton;
class QRadioButton;
class QSpinBox;
class QTableWidget;
class vtkBoxRepresentation;
class vtkBoxWidget2;

namespace avm {

class CurveAnnotationWidget;
class LandmarkPlacementWidget;
class LiveFitView;
class SliceView;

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

// What the last FE export did (the GUI tests and the report use it).
struct FeExportStats {
  int status = -1;       // AvmStatus (-1: none finished yet)
  QString path;          // the file asked for
  QString message;       // the error shown (names the file and the fault) when status != AVM_OK
  AvmFeOptions options{};  // what was exported (solid, layers, thickness)
  double seconds = 0;    // wall time from the start to the GUI taking the result
  double buildMs = 0;    // in the worker: avm_fe_mesh_build
  double writeMs = 0;    // in the worker: the writer (temporary file + rename)
};

class MainWindow : public QMainWindow {
  Q_OBJECT
 public:
  MainWindow(const AvmPluginApi* api, const QString& modulePath, QWidget* parent = nullptr);
  ~MainWindow() override;

  // Inputs. Each returns false and shows the message in the status bar (and stderr) on failure.
  bool openCase(const QString& dir);
  bool openCt(const QString& path);
  bool openSurface(int component, const QString& path);
  bool openTemplate(const QString& path);
  // Open a mesh in the template layout (a fitted or predicted mesh saved earlier) as the current
  // mesh: shown, measured, exported.
  bool openMesh(const QString& path);
  bool loadAnnotations(const QString& dir);
  bool saveAnnotations(const QString& dir);
  void setAutosaveDirectory(const QString& dir) { autosaveOverride_ = dir; }

  enum AnnotationMode { CurvesMode, LandmarksMode, ViewMode };
  void setAnnotationMode(AnnotationMode mode);

  // Fitting.
  bool startFit();
  void cancelFit();
  // True from Run until the result has been drawn (the worker has finished and the final frame
  // is on screen).
  bool fitRunning() const { return thread_ != nullptr || finishing_; }
  const FitRunStats& lastFitStats() const { return stats_; }
  void setColorMode(const QString& mode);  // "component", "distance", or a Verdict metric name
  bool exportMesh(const QString& path);
  // Start the FE export of the current mesh to path (.inp, .feb or .vtu by its suffix) in a
  // worker thread (FeExportWorker.h): shells or solids as `solid` says, with the layer count and
  // wall / leaflet thickness of the Export section's controls. Returns false, with the reason in
  // lastError() and the status bar, when it cannot start (no mesh, another suffix, an export
  // running); else true, and feExportFinished() tells the end. Meanwhile the FE export buttons
  // and options are disabled and a busy bar runs; a failure shows a (non-modal) dialog and a
  // status message naming the file and the fault.
  bool exportFe(const QString& path, bool solid);
  bool feExportBusy() const { return exportThread_ != nullptr; }
  const FeExportStats& lastFeExportStats() const { return feStats_; }
  // The FE options the Export section's controls give (avm_fe_options_default for the rest;
  // solid from the shell / solid radio buttons).
  AvmFeOptions feOptions() const;
  bool saveScreenshot(const QString& path);
  // Measure the current mesh (fitted or predicted; avm_measure.h) into the measurements table.
  bool measureMesh();
  // Fill the measurements table from measures taken elsewhere (the fit worker); status != AVM_OK:
  // the mesh was not measurable, `why` says why.
  bool showMeasures(AvmStatus status, const AvmValveMeasures& m, const QString& why);
  bool saveMeasurements(const QString& path);
  // With a directory set, the Export buttons write there under fixed names (mesh.vtp,
  // valve.inp / valve.feb / valve.vtu, measurements.json, screenshot.png) instead of asking
  // with a file dialog (scripted runs and the GUI tests).
  void setExportDirectory(const QString& dir) { exportDir_ = dir; }
  QTableWidget* measureTable() const { return measureTable_; }
  // Where the current mesh came from: "" (none), "fit" or "inference".
  QString meshSource() const { return meshSource_; }

  // Inference (the shipped UNet-Disp model, avm_infer.h through the plugin table). The ROI is
  // the network's crop: a cube of fixed size (crop voxels x spacing) that the user moves.
  bool inferenceAvailable() const;           // a CT is open and a model is installed
  bool inferenceBusy() const { return inferThread_ != nullptr; }
  bool localiseRoi();                        // start the localiser (worker thread); places the ROI
  bool startInference();                     // start UNet-Disp on the ROI crop (worker thread)
  bool roiPlaced() const { return roiPlaced_; }
  void roiCentre(double c[3]) const;
  double roiHalfExtent() const { return roiHalf_; }
  void setRoiCentre(const double c[3]);      // move the ROI (as a drag of the box does)
  vtkBoxWidget2* roiWidget() const;
  double lastInferenceMs() const { return inferMs_; }
  // Number of line cells of the ROI outline on slice view axis (tests).
  int roiOutlineLines(int axis) const;
  double lastLocaliseMs() const { return localiseMs_; }
  QString lastError() const { return lastError_; }

  // For tests and embedding.
  AnnotationModel* model() const { return model_; }
  CurveAnnotationWidget* curveWidget() const { return curves_; }
  LandmarkPlacementWidget* landmarkWidget() const { return landmarks_; }
  VtkView* view3d() const { return view3d_; }
  vtkRenderer* renderer3d() const { return renderer3d_; }
  SliceView* sliceView(int axis) const { return slices_.at(static_cast<size_t>(axis)); }
  QTableWidget* metricsTable() const { return table_; }
  LiveFitView* fitView() const { return fit_.get(); }
  vtkActor* surfaceActor(int component) const { return surfaceActors_.at(static_cast<size_t>(component)); }
  // The decimated copy of a surface drawn during a live fit (level of detail), and the switch.
  vtkActor* surfaceLodActor(int component) const { return surfaceLodActors_.at(static_cast<size_t>(component)); }
  void showSurfaceLod(bool lod);
  vtkPolyData* surfacePolyData(int component) const { return surfacePd_.at(static_cast<size_t>(component)); }
  const AvmQuadMesh* fittedMesh() const { return fitted_; }
  const AvmPluginApi* api() const { return api_; }
  void renderAll();

 signals:
  void fitFinished(int status);
  void roiPlacedSignal();
  void inferenceFinished(int status);
  void feExportFinished(int status, const QString& path);

 private:
  QWidget* buildInputsSection();
  QWidget* buildAnnotationSection();
  QWidget* buildFittingSection();
  QWidget* buildInferenceSection();
  QWidget* buildExportSection();
  // The Export section's FE choices (thicknesses, layers, shell/solid) from / to the settings.
  void restoreFeSettings();
  void saveFeSettings();
  void fail(const QString& message);
  void showSurface(int component);
  void updateSliceFrames();
  void onFrameReady();
  // One drawing step of a live-fit frame per event-loop turn: step 0 takes the newest frame and
  // renders the 3D view, steps 1..3 render one slice view each (so the heartbeat and user input
  // run between views instead of waiting for all four).
  void frameStep();
  void onFitFinished(int status, const QString& message);
  void finishFitDrawing();
  void fillMetrics(const AvmEvaluation& ev);
  void onFeExportFinished();
  void setFeControlsEnabled(bool enabled);
  std::array<CutPlane, 3> slicePlanes() const;
  void applyFrameCuts(const FitFrame& f);
  void applyColorMode();

  void resetCamera3d();

  const AvmPluginApi* api_;
  AvmContext* ctx_;
  AnnotationModel* model_;
  CurveAnnotationWidget* curves_ = nullptr;
  LandmarkPlacementWidget* landmarks_ = nullptr;
  VtkView* view3d_ = nullptr;
  vtkSmartPointer<vtkRenderer> renderer3d_;
  std::array<SliceView*, 3> slices_{};
  std::array<std::array<int, 3>, AVM_COMPONENT_COUNT + 1> cutIds_{};  // per component (+ fit mesh), per slice
  std::unique_ptr<LiveFitView> fit_;
  std::array<AvmSurface*, AVM_COMPONENT_COUNT> surfaces_{};
  std::array<QString, AVM_COMPONENT_COUNT> surfacePaths_;
  std::array<vtkSmartPointer<vtkPolyData>, AVM_COMPONENT_COUNT> surfacePd_;
  std::array<vtkSmartPointer<vtkActor>, AVM_COMPONENT_COUNT> surfaceActors_;
  // Decimated copies of the target surfaces the 3D view shows while a fit is drawn live (the
  // full surfaces cost most of each redraw with software OpenGL).
  std::array<vtkSmartPointer<vtkPolyData>, AVM_COMPONENT_COUNT> surfaceLod_;
  std::array<vtkSmartPointer<vtkActor>, AVM_COMPONENT_COUNT> surfaceLodActors_;  // keep their own VBOs
  AvmQuadMesh* template_ = nullptr;
  AvmQuadMesh* fitted_ = nullptr;
  AvmVolume* volume_ = nullptr;
  QString caseDir_, autosaveOverride_, lastError_;

  // widgets
  QLabel* inputsLabel_ = nullptr;
  QSpinBox* window_ = nullptr;
  QSpinBox* level_ = nullptr;
  QRadioButton* curvesMode_ = nullptr;
  QRadioButton* landmarksMode_ = nullptr;
  QRadioButton* viewMode_ = nullptr;
  QLabel* autosaveLabel_ = nullptr;
  QPushButton* runFit_ = nullptr;
  QPushButton* cancelFit_ = nullptr;
  QProgressBar* progress_ = nullptr;
  QLabel* fitStatus_ = nullptr;
  QComboBox* colorMode_ = nullptr;
  QTableWidget* table_ = nullptr;
  QTableWidget* measureTable_ = nullptr;
  QString exportDir_, meshSource_;

  // inference
  void setupRoiWidget();
  void onRoiMoved();
  void updateRoiOutline();
  void runInferenceJob(bool localiseOnly);
  void setCurrentMesh(AvmQuadMesh* mesh, const QString& source);
  QString modelPath() const;
  AvmInferModel* inferModel_ = nullptr;  // used only by the inference thread while it runs
  QThread* inferThread_ = nullptr;
  QLabel* inferStatus_ = nullptr;
  QPushButton* placeRoi_ = nullptr;
  QPushButton* runInfer_ = nullptr;
  vtkSmartPointer<vtkBoxWidget2> roiWidget_;
  vtkSmartPointer<vtkBoxRepresentation> roiRep_;
  vtkSmartPointer<vtkPolyData> roiPd_;
  std::array<int, 3> roiCutIds_{{-1, -1, -1}};
  double roiC_[3] = {0, 0, 0};
  double roiHalf_ = 0;
  bool roiPlaced_ = false;
  double inferMs_ = -1, localiseMs_ = -1;

  // FE export (worker thread) and its controls
  QThread* exportThread_ = nullptr;
  FeExportWorker* exportWorker_ = nullptr;
  QElapsedTimer exportClock_;
  FeExportStats feStats_;
  QRadioButton* feShell_ = nullptr;
  QRadioButton* feSolid_ = nullptr;
  QSpinBox* feLayers_ = nullptr;
  QDoubleSpinBox* feWall_ = nullptr;
  QDoubleSpinBox* feLeaflet_ = nullptr;
  std::array<QPushButton*, 3> feButtons_{};  // .inp, .feb, .vtu
  QProgressBar* feProgress_ = nullptr;
  QLabel* feStatus_ = nullptr;
  QPointer<QMessageBox> feErrorBox_;  // the last failure's dialog while it is open

  // fit run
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
  bool rendering3dCounted_ = false;
};

}  // namespace avm
