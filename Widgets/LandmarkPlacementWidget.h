// Landmark placement for the six valve landmarks (H0 H1 H2 C01 C12 C20): the list shows each
// label and whether it is placed; with placement on, a left click on a target surface in the
// 3D view (or on a CT slice, through placeAt()) places the selected landmark and selects the
// next unplaced one. Landmarks are drawn as labelled spheres.
#pragma once

#include "AnnotationModel.h"

#include <QListWidget>
#include <QWidget>

#include <vtkActor.h>
#include <vtkBillboardTextActor3D.h>
#include <vtkSmartPointer.h>
#include <vtkCallbackCommand.h>
#include <vtkCellPicker.h>

#include <array>

class vtkRenderer;
class vtkRenderWindowInteractor;

namespace avm {

class LandmarkPlacementWidget : public QWidget {
  Q_OBJECT
 public:
  explicit LandmarkPlacementWidget(AnnotationModel* model, QWidget* parent = nullptr);
  ~LandmarkPlacementWidget() override;
  void setScene(vtkRenderer* renderer, vtkRenderWindowInteractor* interactor);
  void addPickableSurface(vtkActor* actor);
  void setPlacementEnabled(bool enabled);
  bool placementEnabled() const { return enabled_; }
  void setActiveLandmark(int index);
  int activeLandmark() const { return list_->currentRow(); }
  QListWidget* list() const { return list_; }

 public slots:
  // Place the active landmark at an LPS point (from a slice view click).
  void placeAt(double x, double y, double z);

 signals:
  void renderRequested();

 private:
  static void onClick(vtkObject* caller, unsigned long event, void* self, void* data);
  void refresh();

  AnnotationModel* model_;
  QListWidget* list_;
  vtkRenderer* renderer_ = nullptr;
  vtkRenderWindowInteractor* interactor_ = nullptr;
  vtkSmartPointer<vtkCellPicker> picker_;
  vtkSmartPointer<vtkCallbackCommand> callback_;
  std::array<vtkSmartPointer<vtkActor>, AVM_VALVE_LANDMARK_COUNT> spheres_;
  std::array<vtkSmartPointer<vtkBillboardTextActor3D>, AVM_VALVE_LANDMARK_COUNT> labels_;
  bool enabled_ = false;
};

}  // namespace avm
