// Boundary curve annotation on the target surfaces: the list of the eight template boundary
// curves (name, colour, done-state) and a vtkContourWidget whose nodes are placed on the
// active curve's surface (vtkPolygonalSurfacePointPlacer) and joined by geodesic paths on the
// triangle mesh (vtkPolygonalSurfaceContourLineInterpolator, Dijkstra along mesh edges).
// Left click adds a node (define mode) or grabs and moves one (edit mode), a click on the
// line inserts a node, Delete removes the node under the cursor; Finish ends a curve (the
// wall rims close into loops). Every change is one AnnotationModel edit (undo/redo there).
#pragma once

#include "AnnotationModel.h"

#include <QListWidget>
#include <QPushButton>
#include <QWidget>

#include <vtkActor.h>
#include <vtkSmartPointer.h>
#include <vtkCallbackCommand.h>
#include <vtkContourWidget.h>
#include <vtkOrientedGlyphContourRepresentation.h>
#include <vtkPolygonalSurfaceContourLineInterpolator.h>
#include <vtkPolygonalSurfacePointPlacer.h>
#include <vtkPolyData.h>
#include <vtkRenderer.h>

#include <array>

class vtkRenderWindowInteractor;

namespace avm {

class CurveAnnotationWidget : public QWidget {
  Q_OBJECT
 public:
  explicit CurveAnnotationWidget(AnnotationModel* model, QWidget* parent = nullptr);
  ~CurveAnnotationWidget() override;

  void setScene(vtkRenderer* renderer, vtkRenderWindowInteractor* interactor);
  void setSurface(int component, vtkPolyData* surface, vtkActor* actor);
  void setEditingEnabled(bool enabled);
  bool editingEnabled() const { return editing_; }
  void setActiveCurve(int index);
  int activeCurve() const { return active_; }
  // Recompute every curve's geodesic path from its nodes (after loading annotations).
  void recomputePaths();
  // End the active curve's definition (as a right click does); loops close.
  void finishActiveCurve();
  void clearActiveCurve();
  QListWidget* list() const { return list_; }
  QPushButton* finishButton() const { return finish_; }
  vtkContourWidget* contourWidget() const { return contour_; }
  vtkOrientedGlyphContourRepresentation* representation() const { return rep_; }

 signals:
  void renderRequested();

 private:
  static void onVtkEvent(vtkObject* caller, unsigned long event, void* self, void* data);
  void commitFromWidget();
  void rebuildWidgetFromModel();
  void refreshList();
  void refreshStaticCurves();
  void configurePlacer(vtkOrientedGlyphContourRepresentation* rep, vtkPolygonalSurfacePointPlacer* placer,
                       vtkPolygonalSurfaceContourLineInterpolator* interp, int component);
  void addNodes(vtkOrientedGlyphContourRepresentation* rep, vtkPolygonalSurfacePointPlacer* placer, int component,
                const std::vector<Point3>& nodes);
  static std::vector<Point3> readPath(vtkOrientedGlyphContourRepresentation* rep);
  static std::vector<Point3> readNodes(vtkOrientedGlyphContourRepresentation* rep);
  std::vector<Point3> geodesicPath(int curve, const std::vector<Point3>& nodes);

  AnnotationModel* model_;
  QListWidget* list_;
  QPushButton* finish_;
  QPushButton* clear_;
  vtkRenderer* renderer_ = nullptr;
  vtkRenderWindowInteractor* interactor_ = nullptr;
  vtkSmartPointer<vtkContourWidget> contour_;
  vtkSmartPointer<vtkOrientedGlyphContourRepresentation> rep_;
  vtkSmartPointer<vtkPolygonalSurfacePointPlacer> placer_;
  // One geodesic interpolator per surface: vtkDijkstraGraphGeodesicPath rebuilds its adjacency
  // only when its input is newer than the last build, so switching one interpolator back to an
  // older surface walks the previous surface's graph with this surface's points (garbage and
  // NaN paths, and NaN node display positions that make the contour widget close the loop).
  std::array<vtkSmartPointer<vtkPolygonalSurfaceContourLineInterpolator>, AVM_COMPONENT_COUNT> interps_;
  // A second representation (never shown) that turns stored nodes into geodesic paths.
  vtkSmartPointer<vtkOrientedGlyphContourRepresentation> pathRep_;
  vtkSmartPointer<vtkPolygonalSurfacePointPlacer> pathPlacer_;
  std::array<vtkSmartPointer<vtkPolygonalSurfaceContourLineInterpolator>, AVM_COMPONENT_COUNT> pathInterps_;
  vtkSmartPointer<vtkCallbackCommand> callback_;
  std::array<vtkSmartPointer<vtkPolyData>, AVM_COMPONENT_COUNT> surfaces_;
  std::array<vtkSmartPointer<vtkActor>, AVM_COMPONENT_COUNT> surfaceActors_;
  std::array<vtkSmartPointer<vtkActor>, AVM_FIT_CURVE_COUNT> curveActors_;
  int active_ = 0;
  bool editing_ = false;
  bool syncing_ = false;
};

}  // namespace avm
