#include "SliceView.h"

#include <vtkActor.h>
#include <vtkCallbackCommand.h>
#include <vtkCamera.h>
#include <vtkCommand.h>
#include <vtkCutter.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkImageActor.h>
#include <vtkImageData.h>
#include <vtkImageProperty.h>
#include <vtkInteractorStyleImage.h>
#include <vtkMatrix4x4.h>
#include <vtkPlane.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>

#include <QVBoxLayout>

#include <algorithm>
#include <cmath>

namespace avm {

static const char* axisName(SliceView::Axis a) {
  return a == SliceView::Axial ? "Axial" : (a == SliceView::Coronal ? "Coronal" : "Sagittal");
}

SliceView::SliceView(Axis axis, QWidget* parent)
    : QWidget(parent), axis_(axis), view_(new VtkView(this)),
      slider_(new QSlider(Qt::Horizontal, this)), label_(new QLabel(this)) {
  setObjectName(QString("slice%1").arg(axisName(axis)));
  view_->setObjectName(objectName() + "View");
  slider_->setObjectName(objectName() + "Slider");
  auto window = vtkSmartPointer<vtkGenericOpenGLRenderWindow>::New();
  view_->setRenderWindow(window);
  renderer_ = vtkSmartPointer<vtkRenderer>::New();
  renderer_->SetBackground(0.05, 0.05, 0.05);
  window->AddRenderer(renderer_);
  auto style = vtkSmartPointer<vtkInteractorStyleImage>::New();
  view_->interactor()->SetInteractorStyle(style);
  imageActor_ = vtkSmartPointer<vtkImageActor>::New();
  imageActor_->VisibilityOff();
  imageActor_->GetProperty()->SetInterpolationTypeToLinear();
  renderer_->AddViewProp(imageActor_);
  plane_ = vtkSmartPointer<vtkPlane>::New();
  frame_ = vtkSmartPointer<vtkMatrix4x4>::New();
  callback_ = vtkSmartPointer<vtkCallbackCommand>::New();
  callback_->SetClientData(this);
  callback_->SetCallback(&SliceView::onClick);
  view_->interactor()->AddObserver(vtkCommand::LeftButtonPressEvent, callback_, 10.0f);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(1, 1, 1, 1);
  layout->setSpacing(1);
  label_->setText(axisName(axis));
  layout->addWidget(label_);
  layout->addWidget(view_, 1);
  layout->addWidget(slider_);
  connect(slider_, &QSlider::valueChanged, this, [this](int) {
    updatePlane(false);
    emit planeChanged();
    render();
  });
}

SliceView::~SliceView() = default;

vtkGenericOpenGLRenderWindow* SliceView::renderWindow() const {
  return vtkGenericOpenGLRenderWindow::SafeDownCast(view_->renderWindow());
}

void SliceView::setImage(vtkImageData* image, vtkMatrix4x4* indexToWorld) {
  hasImage_ = image != nullptr;
  imageActor_->SetVisibility(hasImage_);
  if (!image) return;
  image->GetDimensions(dims_);
  image->GetSpacing(spacing_);
  frame_->DeepCopy(indexToWorld);
  // The patient rule (LPS, as the crop and the localiser): this view shows the voxel planes whose
  // normal is the voxel axis nearest to its patient axis, whatever the CT's storage order.
  ia_ = 0;
  for (int a = 1; a < 3; ++a)
    if (std::fabs(frame_->GetElement(axis_, a)) > std::fabs(frame_->GetElement(axis_, ia_))) ia_ = a;
  imageActor_->SetInputData(image);
  imageActor_->SetUserMatrix(frame_);
  showMiddleSlice();
}

void SliceView::showMiddleSlice() {
  slider_->blockSignals(true);
  slider_->setRange(0, dims_[ia_] - 1);
  slider_->setValue(dims_[ia_] / 2);
  slider_->blockSignals(false);
  cameraSet_ = false;
  updatePlane(true);
}

void SliceView::setBounds(const double bounds[6]) {
  if (hasImage_) return;
  frame_->Identity();
  ia_ = axis_;
  for (int a = 0; a < 3; ++a) {
    frame_->SetElement(a, 3, bounds[2 * a]);
    spacing_[a] = 0.5;
    dims_[a] = std::max(1, static_cast<int>(std::ceil((bounds[2 * a + 1] - bounds[2 * a]) / 0.5)) + 1);
  }
  showMiddleSlice();
}

void SliceView::setWindowLevel(double window, double level) {
  imageActor_->GetProperty()->SetColorWindow(window);
  imageActor_->GetProperty()->SetColorLevel(level);
}

int SliceView::addCut(vtkPolyData* pd, const double rgb[3], double lineWidth) {
  auto cutter = vtkSmartPointer<vtkCutter>::New();
  cutter->SetCutFunction(plane_);
  cutter->SetInputData(pd);
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputConnection(cutter->GetOutputPort());
  mapper->ScalarVisibilityOff();
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(rgb[0], rgb[1], rgb[2]);
  actor->GetProperty()->SetLineWidth(lineWidth);
  actor->GetProperty()->LightingOff();
  actor->PickableOff();
  renderer_->AddActor(actor);
  cutters_.push_back(cutter);
  cutActors_.push_back(actor);
  cutOverridden_.push_back(false);
  updatePlane(false);
  return static_cast<int>(cutters_.size()) - 1;
}

void SliceView::setCutInput(int id, vtkPolyData* pd) {
  if (id >= 0 && id < static_cast<int>(cutters_.size())) cutters_[static_cast<size_t>(id)]->SetInputData(pd);
}

void SliceView::setCutLines(int id, vtkPolyData* lines) {
  if (id < 0 || id >= static_cast<int>(cutters_.size())) return;
  const size_t k = static_cast<size_t>(id);
  auto* mapper = vtkPolyDataMapper::SafeDownCast(cutActors_[k]->GetMapper());
  if (lines)
    mapper->SetInputData(lines);
  else if (cutOverridden_[k])
    mapper->SetInputConnection(cutters_[k]->GetOutputPort());
  cutOverridden_[k] = lines != nullptr;
}

vtkPolyData* SliceView::cutOutput(int id) const {
  if (id < 0 || id >= static_cast<int>(cutters_.size())) return nullptr;
  vtkMapper* mapper = cutActors_[static_cast<size_t>(id)]->GetMapper();
  mapper->Update();
  return vtkPolyData::SafeDownCast(mapper->GetInputDataObject(0, 0));
}

void SliceView::plane(double origin[3], double normal[3]) const {
  plane_->GetOrigin(origin);
  plane_->GetNormal(normal);
}

void SliceView::setCutVisible(int id, bool visible) {
  if (id >= 0 && id < static_cast<int>(cutActors_.size())) cutActors_[static_cast<size_t>(id)]->SetVisibility(visible);
}

void SliceView::setSlice(int index) { slider_->setValue(index); }

void SliceView::setSliceThrough(const double p[3]) {
  auto inv = vtkSmartPointer<vtkMatrix4x4>::New();
  vtkMatrix4x4::Invert(frame_, inv);
  const double in[4] = {p[0], p[1], p[2], 1.0};
  double out[4];
  inv->MultiplyPoint(in, out);
  const int s = static_cast<int>(std::lround(out[ia_] / spacing_[ia_]));
  setSlice(std::max(0, std::min(dims_[ia_] - 1, s)));
}

void SliceView::updatePlane(bool resetCamera) {
  const int s = slider_->value();
  double normal[3], origin[3], centre[3];
  // normal: the shown voxel axis, turned to point along +axis_ of the patient (L, P or S)
  const double turn = frame_->GetElement(axis_, ia_) < 0 ? -1.0 : 1.0;
  for (int r = 0; r < 3; ++r) normal[r] = turn * frame_->GetElement(r, ia_);
  double ijkOrigin[4] = {0, 0, 0, 1}, ijkCentre[4];
  ijkOrigin[ia_] = s * spacing_[ia_];
  for (int a = 0; a < 3; ++a) ijkCentre[a] = (a == ia_) ? ijkOrigin[a] : 0.5 * (dims_[a] - 1) * spacing_[a];
  ijkCentre[3] = 1;
  double o4[4], c4[4];
  frame_->MultiplyPoint(ijkOrigin, o4);
  frame_->MultiplyPoint(ijkCentre, c4);
  for (int r = 0; r < 3; ++r) {
    origin[r] = o4[r];
    centre[r] = c4[r];
  }
  plane_->SetOrigin(origin);
  plane_->SetNormal(normal);
  for (size_t k = 0; k < cutters_.size(); ++k)
    if (cutOverridden_[k]) setCutLines(static_cast<int>(k), nullptr);
  int extent[6] = {0, dims_[0] - 1, 0, dims_[1] - 1, 0, dims_[2] - 1};
  extent[2 * ia_] = extent[2 * ia_ + 1] = s;
  imageActor_->SetDisplayExtent(extent);
  // The viewer looks at the plane from: axial below (inferior, -z), coronal the front
  // (anterior, -y), sagittal the patient's left (+x), as radiology viewers do.
  const double toward = (axis_ == Sagittal) ? 1.0 : -1.0;
  double lift[3];
  for (int r = 0; r < 3; ++r) lift[r] = toward * normal[r] * 0.25 * spacing_[ia_];
  for (auto& actor : cutActors_) actor->SetPosition(lift);
  label_->setText(QString("%1  slice %2 / %3").arg(axisName(axis_)).arg(s).arg(dims_[ia_] - 1));
  if (resetCamera || !cameraSet_) {
    vtkCamera* cam = renderer_->GetActiveCamera();
    cam->ParallelProjectionOn();
    cam->SetFocalPoint(centre);
    cam->SetPosition(centre[0] + toward * normal[0] * 500, centre[1] + toward * normal[1] * 500,
                     centre[2] + toward * normal[2] * 500);
    double up[3];
    const int upAxis = (axis_ == Axial) ? 1 : 2;
    const double upSign = (axis_ == Axial) ? -1.0 : 1.0;  // axial: anterior (-y) up
    for (int r = 0; r < 3; ++r) up[r] = upSign * (r == upAxis ? 1.0 : 0.0);  // patient axes, not voxel axes
    cam->SetViewUp(up);
    double half = 0;
    for (int a = 0; a < 3; ++a)
      if (a != ia_) half = std::max(half, 0.5 * (dims_[a] - 1) * spacing_[a]);
    cam->SetParallelScale(half * 1.05 + 1.0);
    renderer_->ResetCameraClippingRange();
    cameraSet_ = true;
  } else {
    vtkCamera* cam = renderer_->GetActiveCamera();
    double fp[3], pos[3];
    cam->GetFocalPoint(fp);
    cam->GetPosition(pos);
    const double d = (origin[0] - fp[0]) * normal[0] + (origin[1] - fp[1]) * normal[1] + (origin[2] - fp[2]) * normal[2];
    for (int r = 0; r < 3; ++r) {
      fp[r] += d * normal[r];
      pos[r] += d * normal[r];
    }
    cam->SetFocalPoint(fp);
    cam->SetPosition(pos);
    renderer_->ResetCameraClippingRange();
  }
}

void SliceView::displayToPlane(double x, double y, double lps[3]) const {
  renderer_->SetDisplayPoint(x, y, 0.0);
  renderer_->DisplayToWorld();
  double w[4];
  renderer_->GetWorldPoint(w);
  if (w[3] != 0.0)
    for (int r = 0; r < 3; ++r) w[r] /= w[3];
  double o[3], n[3];
  plane_->GetOrigin(o);
  plane_->GetNormal(n);
  const double d = (w[0] - o[0]) * n[0] + (w[1] - o[1]) * n[1] + (w[2] - o[2]) * n[2];
  for (int r = 0; r < 3; ++r) lps[r] = w[r] - d * n[r];
}

void SliceView::worldToDisplay(const double lps[3], double display[2]) const {
  renderer_->SetWorldPoint(lps[0], lps[1], lps[2], 1.0);
  renderer_->WorldToDisplay();
  double d[3];
  renderer_->GetDisplayPoint(d);
  display[0] = d[0];
  display[1] = d[1];
}

void SliceView::onClick(vtkObject*, unsigned long, void* self, void*) {
  auto* v = static_cast<SliceView*>(self);
  if (!v->placement_) return;
  const int* pos = v->view_->interactor()->GetEventPosition();
  double p[3];
  v->displayToPlane(pos[0], pos[1], p);
  v->callback_->SetAbortFlag(1);
  emit v->pointClicked(p[0], p[1], p[2]);
}

void SliceView::render() { view_->renderWindow()->Render(); }

}  // namespace avm
