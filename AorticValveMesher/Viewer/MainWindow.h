// The avm-viewer main window, laid out like 3D Slicer: a module panel of collapsible sections
// (Inputs, Annotation, Fitting, Inference, Export: Panels/*, each owning its widgets, worker and
// thread) beside a 3D view and axial / coronal / sagittal slice views. The panels share the
// data and the views through the scene (ViewerScene.h); the window only lays them out, holds
// the menus and the status bar, and wires the panels' few signals to each other. All logic goes
// through the plugin table of the run-time loaded module.
#pragma once

#include <avm/avm_plugin.h>

#include "ViewerScene.h"

#include <QMainWindow>

#include <memory>

namespace avm {

class AnnotationPanel;
class ExportPanel;
class FittingPanel;
class InferencePanel;
class InputsPanel;
class CurveAnnotationWidget;
class LandmarkPlacementWidget;

class MainWindow : public QMainWindow {
  Q_OBJECT
 public:
  MainWindow(const AvmPluginApi* api, const QString& modulePath, QWidget* parent = nullptr);
  ~MainWindow() override;

  ViewerScene* scene() const { return scene_.get(); }
  InputsPanel* inputs() const { return inputs_; }
  AnnotationPanel* annotation() const { return annotation_; }
  FittingPanel* fitting() const { return fitting_; }
  InferencePanel* inference() const { return inference_; }
  ExportPanel* exportPanel() const { return export_; }

  // The views and the annotations (as the scene and the Annotation panel hold them).
  const AvmPluginApi* api() const { return scene_->api(); }
  AnnotationModel* model() const { return scene_->model(); }
  VtkView* view3d() const { return scene_->view3d(); }
  vtkRenderer* renderer3d() const { return scene_->renderer3d(); }
  vtkPolyData* surfacePolyData(int component) const { return scene_->surfacePolyData(component); }
  CurveAnnotationWidget* curveWidget() const;
  LandmarkPlacementWidget* landmarkWidget() const;

 signals:
  // The panels' ends, forwarded (scripts and tests wait on them).
  void fitFinished(int status);
  void roiPlacedSignal();
  void inferenceFinished(int status);
  void feExportFinished(int status, const QString& path);

 private:
  std::unique_ptr<ViewerScene> scene_;
  QWidget* panelScroll_ = nullptr;
  InputsPanel* inputs_ = nullptr;
  AnnotationPanel* annotation_ = nullptr;
  FittingPanel* fitting_ = nullptr;
  InferencePanel* inference_ = nullptr;
  ExportPanel* export_ = nullptr;
};

}  // namespace avm
