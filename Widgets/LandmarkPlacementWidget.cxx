#include "LandmarkPlacementWidget.h"

#include <vtkCallbackCommand.h>
#include <vtkCellPicker.h>
#include <vtkCommand.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>
#include <vtkSphereSource.h>
#include <vtkTextProperty.h>

#include <QVBoxLayout>

namespace avm {

LandmarkPlacementWidget::LandmarkPlacementWidget(AnnotationModel* model, QWidget* parent)
    : QWidget(parent), model_(model), list_(new QListWidget(this)) {
  list_->setObjectName("landmarkList");
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  layout->addWidget(list_);
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i) list_->addItem(AnnotationModel::landmarkLabel(i));
  list_->setMinimumHeight(list_->sizeHintForRow(0) * AVM_VALVE_LANDMARK_COUNT + 6);
  list_->setCurrentRow(0);
  picker_ = vtkSmartPointer<vtkCellPicker>::New();
  picker_->PickFromListOn();
  picker_->SetTolerance(0.0005);
  callback_ = vtkSmartPointer<vtkCallbackCommand>::New();
  callback_->SetClientData(this);
  callback_->SetCallback(&LandmarkPlacementWidget::onClick);
  connect(model_, &AnnotationModel::changed, this, [this](int) { refresh(); });
  refresh();
}

LandmarkPlacementWidget::~LandmarkPlacementWidget() {
  if (interactor_) interactor_->RemoveObserver(callback_);
}

void LandmarkPlacementWidget::setScene(vtkRenderer* renderer, vtkRenderWindowInteractor* interactor) {
  renderer_ = renderer;
  interactor_ = interactor;
  interactor->AddObserver(vtkCommand::LeftButtonPressEvent, callback_, 10.0f);
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i) {
    auto sphere = vtkSmartPointer<vtkSphereSource>::New();
    sphere->SetRadius(0.9);
    sphere->SetThetaResolution(16);
    sphere->SetPhiResolution(12);
    auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
    mapper->SetInputConnection(sphere->GetOutputPort());
    auto& actor = spheres_[static_cast<size_t>(i)];
    actor = vtkSmartPointer<vtkActor>::New();
    actor->SetMapper(mapper);
    actor->GetProperty()->SetColor(i < 3 ? 1.0 : 0.2, i < 3 ? 0.2 : 1.0, 0.9);
    actor->PickableOff();
    actor->VisibilityOff();
    renderer->AddActor(actor);
    auto& text = labels_[static_cast<size_t>(i)];
    text = vtkSmartPointer<vtkBillboardTextActor3D>::New();
    text->SetInput(AnnotationModel::landmarkLabel(i));
    text->GetTextProperty()->SetFontSize(16);
    text->GetTextProperty()->SetColor(1, 1, 1);
    text->SetDisplayOffset(8, 8);
    text->PickableOff();
    text->VisibilityOff();
    renderer->AddActor(text);
  }
  refresh();
}

void LandmarkPlacementWidget::addPickableSurface(vtkActor* actor) { picker_->AddPickList(actor); }

void LandmarkPlacementWidget::setPlacementEnabled(bool enabled) { enabled_ = enabled; }

void LandmarkPlacementWidget::setActiveLandmark(int index) { list_->setCurrentRow(index); }

void LandmarkPlacementWidget::onClick(vtkObject*, unsigned long, void* self, void*) {
  auto* w = static_cast<LandmarkPlacementWidget*>(self);
  if (!w->enabled_ || !w->renderer_ || !w->interactor_) return;
  const int* pos = w->interactor_->GetEventPosition();
  if (!w->picker_->Pick(pos[0], pos[1], 0.0, w->renderer_)) return;
  double p[3];
  w->picker_->GetPickPosition(p);
  w->callback_->SetAbortFlag(1);  // the click was ours: the camera does not move
  w->placeAt(p[0], p[1], p[2]);
}

void LandmarkPlacementWidget::placeAt(double x, double y, double z) {
  const int row = list_->currentRow();
  if (row < 0) return;
  model_->setLandmark(AnnotationModel::landmarkLabel(row), {x, y, z});
  for (int k = 1; k <= AVM_VALVE_LANDMARK_COUNT; ++k) {  // next unplaced label
    const int next = (row + k) % AVM_VALVE_LANDMARK_COUNT;
    if (!model_->state().landmarks.count(AnnotationModel::landmarkLabel(next))) {
      list_->setCurrentRow(next);
      break;
    }
  }
}

void LandmarkPlacementWidget::refresh() {
  const auto& lms = model_->state().landmarks;
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i) {
    auto it = lms.find(AnnotationModel::landmarkLabel(i));
    const bool placed = it != lms.end();
    list_->item(i)->setText(placed ? QString("%1  (%2, %3, %4)")
                                         .arg(AnnotationModel::landmarkLabel(i))
                                         .arg(it->second[0], 0, 'f', 1)
                                         .arg(it->second[1], 0, 'f', 1)
                                         .arg(it->second[2], 0, 'f', 1)
                                   : QString("%1  (not placed)").arg(AnnotationModel::landmarkLabel(i)));
    if (spheres_[static_cast<size_t>(i)]) {
      spheres_[static_cast<size_t>(i)]->SetVisibility(placed);
      labels_[static_cast<size_t>(i)]->SetVisibility(placed);
      if (placed) {
        double p[3] = {it->second[0], it->second[1], it->second[2]};
        spheres_[static_cast<size_t>(i)]->SetPosition(p);
        labels_[static_cast<size_t>(i)]->SetPosition(p);
      }
    }
  }
  emit renderRequested();
}

}  // namespace avm
