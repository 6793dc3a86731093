#include "CurveAnnotationWidget.h"

#include "AvmVtkConvert.h"

#include <vtkCallbackCommand.h>
#include <vtkCellArray.h>
#include <vtkCommand.h>
#include <vtkContourWidget.h>
#include <vtkOrientedGlyphContourRepresentation.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataCollection.h>
#include <vtkPolyDataMapper.h>
#include <vtkPolygonalSurfaceContourLineInterpolator.h>
#include <vtkPolygonalSurfacePointPlacer.h>
#include <vtkProperty.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>

#include <QHBoxLayout>
#include <QPixmap>
#include <QVBoxLayout>

namespace avm {

CurveAnnotationWidget::CurveAnnotationWidget(AnnotationModel* model, QWidget* parent)
    : QWidget(parent), model_(model), list_(new QListWidget(this)),
      finish_(new QPushButton("Finish curve", this)), clear_(new QPushButton("Clear curve", this)) {
  list_->setObjectName("curveList");
  finish_->setObjectName("finishCurve");
  clear_->setObjectName("clearCurve");
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  layout->addWidget(list_);
  auto* buttons = new QHBoxLayout;
  buttons->addWidget(finish_);
  buttons->addWidget(clear_);
  layout->addLayout(buttons);
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
    QPixmap swatch(12, 12);
    swatch.fill(AnnotationModel::curveColor(i));
    list_->addItem(new QListWidgetItem(QIcon(swatch), model_->curveName(i)));
  }
  list_->setMinimumHeight(list_->sizeHintForRow(0) * AVM_FIT_CURVE_COUNT + 6);
  list_->setCurrentRow(0);
  connect(list_, &QListWidget::currentRowChanged, this, &CurveAnnotationWidget::setActiveCurve);
  connect(finish_, &QPushButton::clicked, this, &CurveAnnotationWidget::finishActiveCurve);
  connect(clear_, &QPushButton::clicked, this, &CurveAnnotationWidget::clearActiveCurve);
  connect(model_, &AnnotationModel::changed, this, [this](int what) {
    if (!syncing_ && (what == active_ || what == AnnotationModel::AllChanged)) rebuildWidgetFromModel();
    refreshList();
    refreshStaticCurves();
    emit renderRequested();
  });

  rep_ = vtkSmartPointer<vtkOrientedGlyphContourRepresentation>::New();
  placer_ = vtkSmartPointer<vtkPolygonalSurfacePointPlacer>::New();
  for (size_t c = 0; c < interps_.size(); ++c) {
    interps_[c] = vtkSmartPointer<vtkPolygonalSurfaceContourLineInterpolator>::New();
    pathInterps_[c] = vtkSmartPointer<vtkPolygonalSurfaceContourLineInterpolator>::New();
  }
  rep_->SetPointPlacer(placer_);
  rep_->SetLineInterpolator(interps_[0]);
  rep_->GetLinesProperty()->SetLineWidth(3.0);
  rep_->GetProperty()->SetPointSize(8.0);
  contour_ = vtkSmartPointer<vtkContourWidget>::New();
  contour_->SetRepresentation(rep_);
  contour_->ContinuousDrawOff();
  contour_->FollowCursorOff();
  pathRep_ = vtkSmartPointer<vtkOrientedGlyphContourRepresentation>::New();
  pathPlacer_ = vtkSmartPointer<vtkPolygonalSurfacePointPlacer>::New();
  pathRep_->SetPointPlacer(pathPlacer_);
  pathRep_->SetLineInterpolator(pathInterps_[0]);
  callback_ = vtkSmartPointer<vtkCallbackCommand>::New();
  callback_->SetClientData(this);
  callback_->SetCallback(&CurveAnnotationWidget::onVtkEvent);
  refreshList();
}

CurveAnnotationWidget::~CurveAnnotationWidget() {
  if (interactor_) interactor_->RemoveObserver(callback_);
  if (contour_) contour_->SetEnabled(0);
}

void CurveAnnotationWidget::setScene(vtkRenderer* renderer, vtkRenderWindowInteractor* interactor) {
  renderer_ = renderer;
  interactor_ = interactor;
  contour_->SetInteractor(interactor);
  contour_->SetCurrentRenderer(renderer);
  contour_->AddObserver(vtkCommand::EndInteractionEvent, callback_);
  // After the widget handled a click or a key (lower priority than the widget's own observers).
  interactor->AddObserver(vtkCommand::LeftButtonReleaseEvent, callback_, -1.0f);
  interactor->AddObserver(vtkCommand::RightButtonReleaseEvent, callback_, -1.0f);
  interactor->AddObserver(vtkCommand::KeyReleaseEvent, callback_, -1.0f);
  pathRep_->SetRenderer(renderer);
  rep_->SetRenderer(renderer);
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
    curveActors_[static_cast<size_t>(i)] = vtkSmartPointer<vtkActor>::New();
    auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
    mapper->SetInputData(vtkSmartPointer<vtkPolyData>::New());
    mapper->SetResolveCoincidentTopologyToPolygonOffset();
    curveActors_[static_cast<size_t>(i)]->SetMapper(mapper);
    const QColor c = AnnotationModel::curveColor(i);
    curveActors_[static_cast<size_t>(i)]->GetProperty()->SetColor(c.redF(), c.greenF(), c.blueF());
    curveActors_[static_cast<size_t>(i)]->GetProperty()->SetLineWidth(3.0);
    curveActors_[static_cast<size_t>(i)]->GetProperty()->LightingOff();
    curveActors_[static_cast<size_t>(i)]->PickableOff();
    renderer->AddActor(curveActors_[static_cast<size_t>(i)]);
  }
}

void CurveAnnotationWidget::setSurface(int component, vtkPolyData* surface, vtkActor* actor) {
  surfaces_.at(static_cast<size_t>(component)) = surface;
  surfaceActors_.at(static_cast<size_t>(component)) = actor;
  if (AnnotationModel::curveComponent(active_) == component) rebuildWidgetFromModel();
}

void CurveAnnotationWidget::onVtkEvent(vtkObject*, unsigned long, void* self, void*) {
  auto* w = static_cast<CurveAnnotationWidget*>(self);
  if (w->editing_ && !w->syncing_) w->commitFromWidget();
}

void CurveAnnotationWidget::configurePlacer(vtkOrientedGlyphContourRepresentation* rep,
                                            vtkPolygonalSurfacePointPlacer* placer,
                                            vtkPolygonalSurfaceContourLineInterpolator* interp, int component) {
  if (rep->GetLineInterpolator() != interp) {
    rep->ClearAllNodes();
    rep->SetLineInterpolator(interp);
  }
  placer->RemoveAllProps();
  placer->GetPolys()->RemoveAllItems();
  interp->GetPolys()->RemoveAllItems();
  vtkPolyData* pd = surfaces_.at(static_cast<size_t>(component));
  vtkActor* actor = surfaceActors_.at(static_cast<size_t>(component));
  if (!pd || !actor) return;
  placer->AddProp(actor);
  placer->GetPolys()->AddItem(pd);
  interp->GetPolys()->AddItem(pd);
}

void CurveAnnotationWidget::addNodes(vtkOrientedGlyphContourRepresentation* rep, vtkPolygonalSurfacePointPlacer* placer,
                                     int component, const std::vector<Point3>& nodes) {
  vtkPolyData* pd = surfaces_.at(static_cast<size_t>(component));
  if (!pd) return;
  for (const Point3& node : nodes) {
    double p[3] = {node[0], node[1], node[2]};
    const vtkIdType vertex = pd->FindPoint(p);
    // The geodesic interpolator looks nodes up in the placer; register each one with its
    // nearest surface vertex (a click registers itself through the pick).
    placer->UpdateNodeWorldPosition(p, vertex);
    rep->AddNodeAtWorldPosition(p);
  }
}

std::vector<Point3> CurveAnnotationWidget::readNodes(vtkOrientedGlyphContourRepresentation* rep) {
  std::vector<Point3> nodes;
  for (int n = 0; n < rep->GetNumberOfNodes(); ++n) {
    Point3 p;
    rep->GetNthNodeWorldPosition(n, p.data());
    nodes.push_back(p);
  }
  return nodes;
}

std::vector<Point3> CurveAnnotationWidget::readPath(vtkOrientedGlyphContourRepresentation* rep) {
  std::vector<Point3> path;
  const int nodes = rep->GetNumberOfNodes();
  for (int n = 0; n < nodes; ++n) {
    Point3 p;
    rep->GetNthNodeWorldPosition(n, p.data());
    path.push_back(p);
    const bool lastOpen = (n == nodes - 1) && !rep->GetClosedLoop();
    if (lastOpen) break;
    for (int k = 0; k < rep->GetNumberOfIntermediatePoints(n); ++k) {
      rep->GetIntermediatePointWorldPosition(n, k, p.data());
      if (path.empty() || p != path.back()) path.push_back(p);
    }
  }
  return path;
}

std::vector<Point3> CurveAnnotationWidget::geodesicPath(int curve, const std::vector<Point3>& nodes) {
  const int component = AnnotationModel::curveComponent(curve);
  if (!surfaces_.at(static_cast<size_t>(component)) || nodes.size() < 2 || !renderer_) return nodes;
  configurePlacer(pathRep_, pathPlacer_, pathInterps_.at(static_cast<size_t>(component)), component);
  pathRep_->ClearAllNodes();
  pathRep_->SetClosedLoop(0);
  addNodes(pathRep_, pathPlacer_, component, nodes);
  if (AnnotationModel::curveClosed(curve) && nodes.size() >= 3) pathRep_->SetClosedLoop(1);
  std::vector<Point3> path = readPath(pathRep_);
  pathRep_->ClearAllNodes();
  return path;
}

void CurveAnnotationWidget::recomputePaths() {
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i)
    if (model_->curve(i).nodes.size() >= 2) model_->setCurvePath(i, geodesicPath(i, model_->curve(i).nodes));
}

void CurveAnnotationWidget::commitFromWidget() {
  if (active_ < 0) return;
  const int state = contour_->GetWidgetState();
  if (AnnotationModel::curveClosed(active_) && state == vtkContourWidget::Manipulate && rep_->GetNumberOfNodes() >= 3 &&
      !rep_->GetClosedLoop())
    rep_->SetClosedLoop(1);
  std::vector<Point3> nodes = readNodes(rep_);
  if (nodes == model_->curve(active_).nodes) return;
  syncing_ = true;
  model_->setCurve(active_, nodes, readPath(rep_));
  syncing_ = false;
}

void CurveAnnotationWidget::rebuildWidgetFromModel() {
  if (active_ < 0 || !renderer_) return;
  syncing_ = true;
  const int component = AnnotationModel::curveComponent(active_);
  configurePlacer(rep_, placer_, interps_.at(static_cast<size_t>(component)), component);
  rep_->ClearAllNodes();
  rep_->SetClosedLoop(0);
  const CurveAnnotation& c = model_->curve(active_);
  addNodes(rep_, placer_, component, c.nodes);
  const bool done = model_->curveDone(active_);
  if (AnnotationModel::curveClosed(active_) && done) rep_->SetClosedLoop(1);
  const QColor col = AnnotationModel::curveColor(active_);
  rep_->GetLinesProperty()->SetColor(col.redF(), col.greenF(), col.blueF());
  contour_->SetWidgetState(c.nodes.empty() ? vtkContourWidget::Start
                                           : (done ? vtkContourWidget::Manipulate : vtkContourWidget::Define));
  syncing_ = false;
  refreshStaticCurves();
}

void CurveAnnotationWidget::setActiveCurve(int index) {
  if (index < 0 || index >= AVM_FIT_CURVE_COUNT) return;
  if (list_->currentRow() != index) list_->setCurrentRow(index);
  active_ = index;
  rebuildWidgetFromModel();
  emit renderRequested();
}

void CurveAnnotationWidget::setEditingEnabled(bool enabled) {
  editing_ = enabled;
  if (!interactor_) return;
  if (enabled) rebuildWidgetFromModel();
  contour_->SetEnabled(enabled ? 1 : 0);
  if (enabled) rebuildWidgetFromModel();
  refreshStaticCurves();
  emit renderRequested();
}

void CurveAnnotationWidget::finishActiveCurve() {
  if (active_ < 0 || rep_->GetNumberOfNodes() < 2) return;
  contour_->SetWidgetState(vtkContourWidget::Manipulate);
  commitFromWidget();
  if (AnnotationModel::curveClosed(active_) && rep_->GetNumberOfNodes() >= 3 && !rep_->GetClosedLoop()) {
    rep_->SetClosedLoop(1);
    commitFromWidget();
  }
  // The path changes when a loop closes although the nodes do not: store it.
  model_->setCurvePath(active_, readPath(rep_));
  emit renderRequested();
}

void CurveAnnotationWidget::clearActiveCurve() {
  if (active_ < 0) return;
  model_->setCurve(active_, {}, {});
}

void CurveAnnotationWidget::refreshList() {
  for (int i = 0; i < AVM_FIT_CURVE_COUNT && i < list_->count(); ++i) {
    const bool done = model_->curveDone(i);
    list_->item(i)->setText(QString("%1  (%2, %3 points)")
                                .arg(model_->curveName(i), done ? "done" : "to do")
                                .arg(model_->curve(i).nodes.size()));
    list_->item(i)->setData(Qt::UserRole, done);
  }
}

void CurveAnnotationWidget::refreshStaticCurves() {
  if (!renderer_) return;
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
    vtkActor* actor = curveActors_[static_cast<size_t>(i)];
    const std::vector<Point3>& path = model_->curve(i).path;
    auto pd = vtkSmartPointer<vtkPolyData>::New();
    auto lines = vtkSmartPointer<vtkCellArray>::New();
    const bool loop = AnnotationModel::curveClosed(i) && model_->curveDone(i);
    const bool drawn = path.size() >= 2;
    if (drawn) {
      lines->InsertNextCell(static_cast<vtkIdType>(path.size() + (loop ? 1 : 0)));
      for (size_t k = 0; k < path.size(); ++k) lines->InsertCellPoint(static_cast<vtkIdType>(k));
      if (loop) lines->InsertCellPoint(0);
    }
    // Point3 is a std::array<double, 3>: a path is a contiguous array of xyz triples
    pd->SetPoints(pointsFrom(drawn ? path[0].data() : nullptr, drawn ? path.size() : 0));
    pd->SetLines(lines);
    static_cast<vtkPolyDataMapper*>(actor->GetMapper())->SetInputData(pd);
    actor->SetVisibility(!(editing_ && i == active_));
  }
}

}  // namespace avm
