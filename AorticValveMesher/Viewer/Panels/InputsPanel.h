// The Inputs panel: open a case folder, a CT, target surfaces, a template or a quad mesh (into
// the scene), or a segmentation whose four surfaces are extracted in a worker thread
// (SegmentationWorker.h); the slice views' window / level.
#pragma once

#include "SegmentationWorker.h"
#include "ViewerScene.h"

#include <QWidget>

class QLabel;
class QLineEdit;
class QProgressBar;
class QPushButton;
class QSpinBox;
class QThread;

namespace avm {

class InputsPanel : public QWidget {
  Q_OBJECT
 public:
  InputsPanel(ViewerScene* scene, QWidget* parent = nullptr);
  ~InputsPanel() override;

  // Each returns false and shows the message in the status bar (and stderr) on failure.
  bool openCase(const QString& dir);
  bool openCt(const QString& path);
  bool openSurface(int component, const QString& path);
  bool openTemplate(const QString& path);
  // Open a mesh in the template layout (a fitted or predicted mesh saved earlier) as the current
  // mesh: shown, measured, exported.
  bool openMesh(const QString& path);
  // Start extracting the wall and leaflet surfaces from a segmentation (a label map with the
  // labels of mapText, "wall=1,leaflet0=2,..." as `avm surfaces --map` takes it, empty for the
  // defaults; or a Slicer .seg.nrrd, segments matched by name) in a worker thread, writing them
  // into outDir (empty: <file's folder>/<file's name>_surfaces). The wall is cut at the planes of
  // the rim curves beside the file (wall_inflow.mrk.json, wall_outflow.mrk.json), else of the
  // rims drawn in the Annotation panel, else where the labelled root ends. Returns false with the reason
  // when it cannot start; else segmentationFinished() tells the end: on success the four
  // surfaces are the targets (as an opened case folder's) and the report is shown; on failure
  // nothing changes and the message names the file (and the label or segment).
  bool openSegmentation(const QString& path, const QString& mapText = QString(), const QString& outDir = QString());
  void cancelSegmentation();
  bool segmentationBusy() const { return segThread_ != nullptr; }
  // The last extraction: its status (AvmStatus, -1 before any), message and report.
  int lastSegmentationStatus() const { return segResult_.status; }
  const SegmentationResult& lastSegmentation() const { return segResult_; }
  QString segmentationReportText() const;

 signals:
  void segmentationFinished(int status);

 private:
  void onSegmentationFinished();
  // What opening a case does once its surfaces are in the scene: the template, the camera, the
  // annotations' autosave, the summary.
  void finishCaseOpen(const QString& dir, const QString& what);
  ViewerScene* scene_;
  const AvmPluginApi* api_;
  QLabel* inputsLabel_ = nullptr;
  QSpinBox* window_ = nullptr;
  QSpinBox* level_ = nullptr;
  QLineEdit* segMap_ = nullptr;
  QProgressBar* segProgress_ = nullptr;
  QPushButton* segCancel_ = nullptr;
  QLabel* segReport_ = nullptr;
  QThread* segThread_ = nullptr;
  SegmentationWorker* segWorker_ = nullptr;
  SegmentationResult segResult_;
  QString segPlanesFrom_;
};

}  // namespace avm
