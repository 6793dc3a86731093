#include "AnnotationPanel.h"

#include "CurveAnnotationWidget.h"
#include "LandmarkPlacementWidget.h"
#include "SliceView.h"

#include <vtkRenderWindow.h>

#include <QDir>
#include <QFileDialog>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QRadioButton>
#include <QStandardPaths>
#include <QVBoxLayout>

namespace avm {

AnnotationPanel::AnnotationPanel(ViewerScene* scene, QWidget* parent) : QWidget(parent), scene_(scene) {
  AnnotationModel* model = scene_->model();
  curves_ = new CurveAnnotationWidget(model, this);
  curves_->setScene(scene_->renderer3d(), scene_->view3d()->interactor());
  landmarks_ = new LandmarkPlacementWidget(model, this);
  landmarks_->setScene(scene_->renderer3d(), scene_->view3d()->interactor());
  connect(curves_, &CurveAnnotationWidget::renderRequested, this, [this] { scene_->view3d()->renderWindow()->Render(); });
  connect(landmarks_, &LandmarkPlacementWidget::renderRequested, this,
          [this] { scene_->view3d()->renderWindow()->Render(); });
  for (SliceView* s : scene_->sliceViews())
    connect(s, &SliceView::pointClicked, this, [this](double x, double y, double z) { landmarks_->placeAt(x, y, z); });
  connect(scene_, &ViewerScene::surfaceShown, this, &AnnotationPanel::onSurfaceShown);
  connect(scene_, &ViewerScene::caseOpened, this, &AnnotationPanel::onCaseOpened);

  auto* layout = new QVBoxLayout(this);
  auto* modes = new QHBoxLayout;
  viewMode_ = new QRadioButton("View");
  curvesMode_ = new QRadioButton("Draw curves");
  landmarksMode_ = new QRadioButton("Place landmarks");
  curvesMode_->setObjectName("modeCurves");
  landmarksMode_->setObjectName("modeLandmarks");
  viewMode_->setObjectName("modeView");
  for (QRadioButton* r : {viewMode_, curvesMode_, landmarksMode_}) modes->addWidget(r);
  layout->addLayout(modes);
  connect(curvesMode_, &QRadioButton::toggled, this, [this](bool on) { if (on) setAnnotationMode(ViewerScene::CurvesMode); });
  connect(landmarksMode_, &QRadioButton::toggled, this,
          [this](bool on) { if (on) setAnnotationMode(ViewerScene::LandmarksMode); });
  connect(viewMode_, &QRadioButton::toggled, this, [this](bool on) { if (on) setAnnotationMode(ViewerScene::ViewMode); });
  layout->addWidget(new QLabel("Boundary curves (click on the surface; Finish ends a curve):"));
  layout->addWidget(curves_);
  layout->addWidget(new QLabel("Landmarks (click on a surface or a slice):"));
  layout->addWidget(landmarks_);
  auto* buttons = new QHBoxLayout;
  auto* undo = new QPushButton("Undo");
  auto* redo = new QPushButton("Redo");
  auto* save = new QPushButton("Save...");
  auto* load = new QPushButton("Load...");
  undo->setObjectName("undo");
  redo->setObjectName("redo");
  for (QPushButton* b : {undo, redo, save, load}) buttons->addWidget(b);
  layout->addLayout(buttons);
  connect(undo, &QPushButton::clicked, model, &AnnotationModel::undo);
  connect(redo, &QPushButton::clicked, model, &AnnotationModel::redo);
  connect(save, &QPushButton::clicked, this, [this] {
    const QString d = QFileDialog::getExistingDirectory(this, "Save annotations (.mrk.json) into");
    if (!d.isEmpty()) saveAnnotations(d);
  });
  connect(load, &QPushButton::clicked, this, [this] {
    const QString d = QFileDialog::getExistingDirectory(this, "Load annotations (.mrk.json) from");
    if (!d.isEmpty()) loadAnnotations(d);
  });
  autosaveLabel_ = new QLabel("Autosave: off (no case open)");
  autosaveLabel_->setWordWrap(true);
  layout->addWidget(autosaveLabel_);
}

void AnnotationPanel::setAnnotationMode(ViewerScene::AnnotationMode mode) {
  QRadioButton* r = mode == ViewerScene::CurvesMode ? curvesMode_
                                                    : (mode == ViewerScene::LandmarksMode ? landmarksMode_ : viewMode_);
  if (r && !r->isChecked()) {
    r->setChecked(true);  // re-enters through toggled
    return;
  }
  curves_->setEditingEnabled(mode == ViewerScene::CurvesMode);
  landmarks_->setPlacementEnabled(mode == ViewerScene::LandmarksMode);
  for (SliceView* s : scene_->sliceViews()) s->setPlacementEnabled(mode == ViewerScene::LandmarksMode);
  scene_->setAnnotationModeValue(mode);  // the ROI box takes clicks only in View mode
  scene_->renderAll();
}

void AnnotationPanel::onSurfaceShown(int component) {
  const size_t c = static_cast<size_t>(component);
  if (!pickable_[c]) {
    landmarks_->addPickableSurface(scene_->surfaceActor(component));
    pickable_[c] = true;
  }
  curves_->setSurface(component, scene_->surfacePolyData(component), scene_->surfaceActor(component));
}

void AnnotationPanel::onCaseOpened(const QString& caseDir) {
  // Restore the autosave of this case when there is one, then keep autosaving.
  const QString autosave = !autosaveOverride_.isEmpty()
                               ? autosaveOverride_
                               : QStandardPaths::writableLocation(QStandardPaths::AppDataLocation) + "/autosave/" +
                                     QFileInfo(caseDir).fileName();
  const bool restore = !QDir(autosave).entryList({"*.mrk.json"}, QDir::Files).isEmpty();
  if (restore) loadAnnotations(autosave);
  scene_->model()->setAutosaveDirectory(autosave);
  autosaveLabel_->setText(QString("Autosave after every edit: %1%2").arg(autosave, restore ? " (restored)" : ""));
}

bool AnnotationPanel::loadAnnotations(const QString& dir) {
  QString err;
  if (!scene_->model()->load(dir, &err)) {
    scene_->fail(err);
    return false;
  }
  curves_->recomputePaths();
  curves_->setActiveCurve(curves_->activeCurve());
  scene_->renderAll();
  return true;
}

bool AnnotationPanel::saveAnnotations(const QString& dir) {
  QString err;
  if (!scene_->model()->save(dir, &err)) {
    scene_->fail(err);
    return false;
  }
  scene_->status("Annotations saved to " + dir);
  return true;
}

}  // namespace avm
