// The Annotation panel: the interaction mode (view, draw curves, place landmarks), the boundary
// curve and landmark widgets, undo / redo, saving and loading the annotations (.mrk.json), and
// autosave per case.
#pragma once

#include "ViewerScene.h"

#include <QWidget>

#include <array>

class QLabel;
class QRadioButton;

namespace avm {

class CurveAnnotationWidget;
class LandmarkPlacementWidget;

class AnnotationPanel : public QWidget {
  Q_OBJECT
 public:
  AnnotationPanel(ViewerScene* scene, QWidget* parent = nullptr);

  void setAnnotationMode(ViewerScene::AnnotationMode mode);
  bool loadAnnotations(const QString& dir);
  bool saveAnnotations(const QString& dir);
  // Autosave into dir instead of the per-case folder under the application data folder.
  void setAutosaveDirectory(const QString& dir) { autosaveOverride_ = dir; }
  CurveAnnotationWidget* curveWidget() const { return curves_; }
  LandmarkPlacementWidget* landmarkWidget() const { return landmarks_; }

 private:
  void onSurfaceShown(int component);
  void onCaseOpened(const QString& dir);

  ViewerScene* scene_;
  CurveAnnotationWidget* curves_ = nullptr;
  LandmarkPlacementWidget* landmarks_ = nullptr;
  QRadioButton* curvesMode_ = nullptr;
  QRadioButton* landmarksMode_ = nullptr;
  QRadioButton* viewMode_ = nullptr;
  QLabel* autosaveLabel_ = nullptr;
  QString autosaveOverride_;
  std::array<bool, AVM_COMPONENT_COUNT> pickable_{};
};

}  // namespace avm
