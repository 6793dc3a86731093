#include "ViewerScene.h"

#include "AvmVtkConvert.h"
#include "LiveFitView.h"
#include "SliceView.h"

#include <vtkCamera.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkQuadricDecimation.h>
#include <vtkRenderWindowInteractor.h>

#include <QStatusBar>
#include <QWidget>

#include <algorithm>
#include <cstdio>

namespace avm {

ViewerScene::ViewerScene(const AvmPluginApi* api, QWidget* window)
    : api_(api), ctx_(api->context_create()), model_(new AnnotationModel(api, this)), window_(window) {
  view3d_ = new VtkView(window);
  view3d_->setObjectName("view3d");
  auto renderWindow = vtkSmartPointer<vtkGenericOpenGLRenderWindow>::New();
  view3d_->setRenderWindow(renderWindow);
  renderer3d_ = vtkSmartPointer<vtkRenderer>::New();
  renderer3d_->SetBackground(0.32, 0.34, 0.43);
  renderer3d_->SetBackground2(0.05, 0.05, 0.1);
  renderer3d_->GradientBackgroundOn();
  renderWindow->AddRenderer(renderer3d_);
  view3d_->interactor()->SetInteractorStyle(vtkSmartPointer<vtkInteractorStyleTrackballCamera>::New());
  fit_ = std::make_unique<LiveFitView>(renderer3d_);
  const SliceView::Axis axes[3] = {SliceView::Sagittal, SliceView::Coronal, SliceView::Axial};
  for (SliceView::Axis a : axes) slices_[static_cast<size_t>(a)] = new SliceView(a, window);
  for (size_t a = 0; a < 3; ++a) {
    const double rgb[3] = {0.9, 0.9, 0.3};
    meshCutIds_[a] = slices_[a]->addCut(fit_->mesh(), rgb, 1.5);
    slices_[a]->setCutVisible(meshCutIds_[a], false);
  }
}

ViewerScene::~ViewerScene() {
  for (AvmSurface* s : surfaces_) api_->surface_destroy(s);
  api_->quadmesh_destroy(template_);
  api_->quadmesh_destroy(mesh_);
  api_->volume_destroy(volume_);
  api_->context_destroy(ctx_);
}

void ViewerScene::fail(const QString& message) {
  lastError_ = message;
  std::fprintf(stderr, "avm-viewer: %s\n", message.toLocal8Bit().constData());
  status(message);
}

void ViewerScene::status(const QString& message) {
  if (statusBar_) statusBar_->showMessage(message);
}

std::array<CutPlane, 3> ViewerScene::slicePlanes() const {
  std::array<CutPlane, 3> planes;
  for (size_t a = 0; a < 3; ++a) slices_[a]->plane(planes[a].origin.data(), planes[a].normal.data());
  return planes;
}

void ViewerScene::renderAll() {
  view3d_->renderWindow()->Render();
  for (SliceView* s : slices_) s->render();
}

void ViewerScene::resetCamera3d() {
  renderer3d_->ResetCamera();
  vtkCamera* cam = renderer3d_->GetActiveCamera();
  // Look at the valve from the side, outflow (+z in the synthetic frame) up.
  double fp[3];
  cam->GetFocalPoint(fp);
  const double d = cam->GetDistance();
  cam->SetPosition(fp[0], fp[1] - d, fp[2] + 0.35 * d);
  cam->SetViewUp(0, 0, 1);
  renderer3d_->ResetCamera();
  renderer3d_->ResetCameraClippingRange();
}

void ViewerScene::updateSliceFrames() {
  if (volume_) return;
  double b[6] = {1e300, -1e300, 1e300, -1e300, 1e300, -1e300};
  bool any = false;
  for (const auto& pd : surfacePd_) {
    if (!pd) continue;
    double s[6];
    pd->GetBounds(s);
    for (int a = 0; a < 3; ++a) {
      b[2 * a] = std::min(b[2 * a], s[2 * a] - 5);
      b[2 * a + 1] = std::max(b[2 * a + 1], s[2 * a + 1] + 5);
    }
    any = true;
  }
  if (any)
    for (SliceView* s : slices_) s->setBounds(b);
}

void ViewerScene::setSurface(int component, AvmSurface* s, const QString& path) {
  const size_t c = static_cast<size_t>(component);
  api_->surface_destroy(surfaces_[c]);
  surfaces_[c] = s;
  surfacePaths_[c] = path;
  showSurface(component);
  updateSliceFrames();
}

void ViewerScene::showSurface(int component) {
  const size_t c = static_cast<size_t>(component);
  surfacePd_[c] = surfaceToPolyData(*api_, surfaces_[c]);
  if (!surfaceActors_[c]) {
    surfaceActors_[c] = vtkSmartPointer<vtkActor>::New();
    surfaceActors_[c]->SetMapper(vtkSmartPointer<vtkPolyDataMapper>::New());
    const QColor q = AnnotationModel::componentColor(component);
    surfaceActors_[c]->GetProperty()->SetColor(q.redF(), q.greenF(), q.blueF());
    if (component == AVM_COMPONENT_WALL) surfaceActors_[c]->GetProperty()->SetOpacity(0.45);
    renderer3d_->AddActor(surfaceActors_[c]);
    // The decimated copy drawn while a fit runs: its own actor and mapper, so switching between
    // the two is a visibility flip and neither rebuilds its OpenGL buffers.
    surfaceLodActors_[c] = vtkSmartPointer<vtkActor>::New();
    surfaceLodActors_[c]->SetMapper(vtkSmartPointer<vtkPolyDataMapper>::New());
    surfaceLodActors_[c]->GetProperty()->DeepCopy(surfaceActors_[c]->GetProperty());
    surfaceLodActors_[c]->PickableOff();
    surfaceLodActors_[c]->VisibilityOff();
    renderer3d_->AddActor(surfaceLodActors_[c]);
    for (size_t a = 0; a < 3; ++a) {
      const double rgb[3] = {q.redF(), q.greenF(), q.blueF()};
      surfaceCutIds_[c][a] = slices_[a]->addCut(surfacePd_[c], rgb, 2.0);
    }
  }
  static_cast<vtkPolyDataMapper*>(surfaceActors_[c]->GetMapper())->SetInputData(surfacePd_[c]);
  surfaceLod_[c] = surfacePd_[c];
  const vtkIdType cells = surfacePd_[c]->GetNumberOfCells();
  const double lodCells = 3000.0;
  if (cells > lodCells) {
    auto decimate = vtkSmartPointer<vtkQuadricDecimation>::New();
    decimate->SetInputData(surfacePd_[c]);
    decimate->SetTargetReduction(1.0 - lodCells / static_cast<double>(cells));
    decimate->Update();
    surfaceLod_[c] = decimate->GetOutput();
  }
  static_cast<vtkPolyDataMapper*>(surfaceLodActors_[c]->GetMapper())->SetInputData(surfaceLod_[c]);
  for (size_t a = 0; a < 3; ++a) slices_[a]->setCutInput(surfaceCutIds_[c][a], surfacePd_[c]);
  emit surfaceShown(component);
}

void ViewerScene::showSurfaceLod(bool lod) {
  for (size_t c = 0; c < surfaceActors_.size(); ++c)
    if (surfaceActors_[c] && surfaceLodActors_[c]) {
      surfaceActors_[c]->SetVisibility(!lod);
      surfaceLodActors_[c]->SetVisibility(lod);
    }
}

void ViewerScene::setTemplate(AvmQuadMesh* m) {
  api_->quadmesh_destroy(template_);
  template_ = m;
}

void ViewerScene::setVolume(AvmVolume* v) {
  api_->volume_destroy(volume_);
  volume_ = v;
  emit volumeChanged();
}

void ViewerScene::setCurrentMesh(AvmQuadMesh* mesh, const QString& source) {
  api_->quadmesh_destroy(mesh_);
  mesh_ = mesh;
  meshSource_ = source;
  fit_->setMesh(quadMeshToPolyData(*api_, mesh_));
  fit_->setEdgesVisible(true);
  for (size_t a = 0; a < 3; ++a) {
    slices_[a]->setCutInput(meshCutIds_[a], fit_->mesh());
    slices_[a]->setCutLines(meshCutIds_[a], nullptr);
    slices_[a]->setCutVisible(meshCutIds_[a], true);
  }
  emit currentMeshChanged(source);
  renderAll();
}

void ViewerScene::adoptFitResult(AvmQuadMesh* mesh) {
  api_->quadmesh_destroy(mesh_);
  mesh_ = mesh;
  meshSource_ = "fit";
  emit currentMeshChanged(meshSource_);
}

void ViewerScene::setFitBusy(bool busy) {
  fitBusy_ = busy;
  emit busyChanged();
}

void ViewerScene::setInferenceBusy(bool busy) {
  inferBusy_ = busy;
  emit busyChanged();
}

void ViewerScene::setSurfacesBusy(bool busy) {
  surfacesBusy_ = busy;
  emit busyChanged();
}

void ViewerScene::setAnnotationModeValue(AnnotationMode mode) {
  mode_ = mode;
  emit annotationModeChanged(static_cast<int>(mode));
}

}  // namespace avm
