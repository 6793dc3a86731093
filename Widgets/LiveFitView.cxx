#include "LiveFitView.h"

#include "AnnotationModel.h"
#include "AvmVtkConvert.h"

#include <vtkActor.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkLookupTable.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkTextProperty.h>

namespace avm {

LiveFitView::LiveFitView(vtkRenderer* renderer) : renderer_(renderer) {
  mesh_ = vtkSmartPointer<vtkPolyData>::New();
  mapper_ = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper_->SetInputData(mesh_);
  actor_ = vtkSmartPointer<vtkActor>::New();
  actor_->SetMapper(mapper_);
  actor_->GetProperty()->EdgeVisibilityOn();
  actor_->GetProperty()->SetEdgeColor(0.15, 0.15, 0.2);
  actor_->GetProperty()->SetLineWidth(0.5);
  actor_->PickableOff();
  actor_->VisibilityOff();
  renderer_->AddActor(actor_);
  bar_ = vtkSmartPointer<vtkScalarBarActor>::New();
  bar_->SetNumberOfLabels(5);
  bar_->SetMaximumWidthInPixels(90);
  bar_->SetPosition(0.88, 0.1);
  bar_->SetWidth(0.1);
  bar_->SetHeight(0.8);
  bar_->GetTitleTextProperty()->SetFontSize(12);
  bar_->VisibilityOff();
  renderer_->AddActor2D(bar_);
}

LiveFitView::~LiveFitView() = default;

void LiveFitView::setMesh(vtkPolyData* mesh) {
  mesh_->DeepCopy(mesh);
  actor_->VisibilityOn();
  colorByComponent();
}

vtkPolyData* LiveFitView::mesh() const { return mesh_; }
vtkActor* LiveFitView::actor() const { return actor_; }

void LiveFitView::setVisible(bool visible) {
  actor_->SetVisibility(visible);
  if (!visible) bar_->VisibilityOff();
}

void LiveFitView::updatePoints(const double* xyz, size_t n) {
  if (static_cast<size_t>(mesh_->GetNumberOfPoints()) != n) return;
  if (mesh_->GetPoints() && mesh_->GetPoints()->GetDataType() != VTK_DOUBLE) {
    // after swapPoints(): own double points again (the swapped ones may be shared)
    mesh_->SetPoints(pointsFrom(xyz, n));
    mesh_->Modified();
    return;
  }
  setPolyDataPoints(mesh_, xyz, n);
}

void LiveFitView::swapPoints(vtkPoints* points) {
  if (!points || points->GetNumberOfPoints() != mesh_->GetNumberOfPoints()) return;
  mesh_->SetPoints(points);
  mesh_->Modified();
}

void LiveFitView::setEdgesVisible(bool visible) { actor_->GetProperty()->SetEdgeVisibility(visible); }

void LiveFitView::colorByComponent() {
  auto lut = vtkSmartPointer<vtkLookupTable>::New();
  lut->SetNumberOfTableValues(AVM_COMPONENT_COUNT);
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const QColor q = AnnotationModel::componentColor(c).lighter(125);
    lut->SetTableValue(c, q.redF(), q.greenF(), q.blueF(), 1.0);
  }
  lut->SetTableRange(0, AVM_COMPONENT_COUNT - 1);
  lut->Build();
  mapper_->SetLookupTable(lut);
  mapper_->SetScalarModeToUseCellFieldData();
  mapper_->SelectColorArray("ComponentId");
  mapper_->SetScalarRange(0, AVM_COMPONENT_COUNT - 1);
  mapper_->ScalarVisibilityOn();
  bar_->VisibilityOff();
  title_ = "component";
}

void LiveFitView::colorByScalars(const std::string& title, const std::vector<double>& values, bool point, double lo,
                                 double hi) {
  auto array = vtkSmartPointer<vtkDoubleArray>::New();
  array->SetName(title.c_str());
  array->SetNumberOfValues(static_cast<vtkIdType>(values.size()));
  for (size_t i = 0; i < values.size(); ++i) array->SetValue(static_cast<vtkIdType>(i), values[i]);
  if (point)
    mesh_->GetPointData()->AddArray(array);
  else
    mesh_->GetCellData()->AddArray(array);
  auto lut = vtkSmartPointer<vtkLookupTable>::New();
  lut->SetHueRange(0.667, 0.0);
  lut->SetTableRange(lo, hi);
  lut->Build();
  mapper_->SetLookupTable(lut);
  if (point)
    mapper_->SetScalarModeToUsePointFieldData();
  else
    mapper_->SetScalarModeToUseCellFieldData();
  mapper_->SelectColorArray(title.c_str());
  mapper_->SetScalarRange(lo, hi);
  mapper_->ScalarVisibilityOn();
  bar_->SetLookupTable(lut);
  bar_->SetTitle(title.c_str());
  bar_->VisibilityOn();
  title_ = title;
}

}  // namespace avm
