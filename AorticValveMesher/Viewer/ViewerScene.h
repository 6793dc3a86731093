// What the viewer's panels share, in the manner of Slicer's scene: the loaded data (target
// surfaces, template, CT, the current quad mesh), the views that show them (the 3D view, the
// three slice views, the quad mesh's actor) and the annotation model. Panels change the data
// through it and learn of each other's changes by its signals; none holds a pointer to another.
#pragma once

#include <avm/avm_plugin.h>

#include "AnnotationModel.h"
#include "FitWorker.h"
#include "VtkView.h"

#include <QObject>
#include <QString>

#include <vtkActor.h>
#include <vtkPolyData.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>

#include <array>
#include <memory>

class QStatusBar;
class QWidget;

namespace avm {

class LiveFitView;
class SliceView;

class ViewerScene : public QObject {
  Q_OBJECT
 public:
  enum AnnotationMode { CurvesMode, LandmarksMode, ViewMode };
  // The views are created as children of window (the main window lays them out). The owner
  // destroys the panels (and so ends their jobs) before the scene.
  ViewerScene(const AvmPluginApi* api, QWidget* window);
  ~ViewerScene() override;

  const AvmPluginApi* api() const { return api_; }
  AvmContext* context() const { return ctx_; }
  AnnotationModel* model() const { return model_; }

  // Views.
  VtkView* view3d() const { return view3d_; }
  vtkRenderer* renderer3d() const { return renderer3d_; }
  SliceView* sliceView(int axis) const { return slices_.at(static_cast<size_t>(axis)); }
  const std::array<SliceView*, 3>& sliceViews() const { return slices_; }
  LiveFitView* fitView() const { return fit_.get(); }
  // The slice view cut id of the current mesh on view axis (its lines on the slices).
  int meshCutId(int axis) const { return meshCutIds_[static_cast<size_t>(axis)]; }
  std::array<CutPlane, 3> slicePlanes() const;
  void renderAll();
  void resetCamera3d();
  // Fit the slice views' sweep to the surfaces when no CT is open.
  void updateSliceFrames();

  // Target surfaces (component order: wall, leaflet0..2).
  // Takes s over as component's surface (read from path, or "" when it has no file) and shows it.
  void setSurface(int component, AvmSurface* s, const QString& path);
  const AvmSurface* surface(int component) const { return surfaces_.at(static_cast<size_t>(component)); }
  QString surfacePath(int component) const { return surfacePaths_.at(static_cast<size_t>(component)); }
  vtkPolyData* surfacePolyData(int component) const { return surfacePd_.at(static_cast<size_t>(component)); }
  vtkActor* surfaceActor(int component) const { return surfaceActors_.at(static_cast<size_t>(component)); }
  // The decimated copy of a surface drawn during a live fit (level of detail), and the switch.
  vtkActor* surfaceLodActor(int component) const { return surfaceLodActors_.at(static_cast<size_t>(component)); }
  void showSurfaceLod(bool lod);

  // The quad template the fit deforms (taken over).
  void setTemplate(AvmQuadMesh* m);
  const AvmQuadMesh* templateMesh() const { return template_; }
  // The CT (taken over); emits volumeChanged.
  void setVolume(AvmVolume* v);
  const AvmVolume* volume() const { return volume_; }
  QString caseDir() const { return caseDir_; }
  void setCaseDir(const QString& dir) { caseDir_ = dir; }

  // The current quad mesh (fitted, predicted or opened): what is measured and exported.
  const AvmQuadMesh* currentMesh() const { return mesh_; }
  // "" (none), "fit", "inference" or "file".
  QString meshSource() const { return meshSource_; }
  // Take mesh over as the current mesh and show it (3D view, its lines on the slices); emits
  // currentMeshChanged.
  void setCurrentMesh(AvmQuadMesh* mesh, const QString& source);
  // The same for a fit's result, whose drawing the fitting panel does itself (the live view's
  // mesh already has the result's topology).
  void adoptFitResult(AvmQuadMesh* mesh);

  // Jobs that exclude each other (a fit and an inference both replace the current mesh).
  bool fitBusy() const { return fitBusy_; }
  bool inferenceBusy() const { return inferBusy_; }
  // Surfaces being extracted from a segmentation (they replace the targets when done).
  bool surfacesBusy() const { return surfacesBusy_; }
  void setFitBusy(bool busy);
  void setInferenceBusy(bool busy);
  void setSurfacesBusy(bool busy);

  AnnotationMode annotationMode() const { return mode_; }
  void setAnnotationModeValue(AnnotationMode mode);

  // Messages: fail() records the error (lastError), prints it to stderr and shows it in the
  // status bar; status() only shows.
  void setStatusBar(QStatusBar* bar) { statusBar_ = bar; }
  void fail(const QString& message);
  void status(const QString& message);
  QString lastError() const { return lastError_; }
  void setLastError(const QString& message) { lastError_ = message; }
  // The top-level window (screenshots).
  QWidget* window() const { return window_; }

 signals:
  void surfaceShown(int component);   // a target surface was (re)placed: its actor and polydata
  void volumeChanged();
  void currentMeshChanged(const QString& source);
  void busyChanged();
  void annotationModeChanged(int mode);
  void caseOpened(const QString& dir);  // InputsPanel::openCase, before its final render

 public:
  void emitCaseOpened(const QString& dir) { emit caseOpened(dir); }

 private:
  void showSurface(int component);

  const AvmPluginApi* api_;
  AvmContext* ctx_;
  AnnotationModel* model_;
  QWidget* window_;
  QStatusBar* statusBar_ = nullptr;
  VtkView* view3d_ = nullptr;
  vtkSmartPointer<vtkRenderer> renderer3d_;
  std::array<SliceView*, 3> slices_{};
  std::unique_ptr<LiveFitView> fit_;
  std::array<int, 3> meshCutIds_{{-1, -1, -1}};
  std::array<std::array<int, 3>, AVM_COMPONENT_COUNT> surfaceCutIds_{};
  std::array<AvmSurface*, AVM_COMPONENT_COUNT> surfaces_{};
  std::array<QString, AVM_COMPONENT_COUNT> surfacePaths_;
  std::array<vtkSmartPointer<vtkPolyData>, AVM_COMPONENT_COUNT> surfacePd_;
  std::array<vtkSmartPointer<vtkActor>, AVM_COMPONENT_COUNT> surfaceActors_;
  // Decimated copies of the target surfaces the 3D view shows while a fit is drawn live (the
  // full surfaces cost most of each redraw with software OpenGL); own actors keep their VBOs.
  std::array<vtkSmartPointer<vtkPolyData>, AVM_COMPONENT_COUNT> surfaceLod_;
  std::array<vtkSmartPointer<vtkActor>, AVM_COMPONENT_COUNT> surfaceLodActors_;
  AvmQuadMesh* template_ = nullptr;
  AvmQuadMesh* mesh_ = nullptr;
  AvmVolume* volume_ = nullptr;
  QString caseDir_, lastError_, meshSource_;
  bool fitBusy_ = false, inferBusy_ = false, surfacesBusy_ = false;
  AnnotationMode mode_ = ViewMode;
};

}  // namespace avm
