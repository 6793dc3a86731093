// The template / fitted quad mesh in the 3D view: its actor, node updates while the fit runs
// (the points are replaced, the next render shows them), colouring by component, by a node
// scalar (distance to target) or a cell scalar (a Verdict metric), with a colour bar.
#pragma once

#include <vtkSmartPointer.h>
#include <vtkActor.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>

#include <string>
#include <vector>


namespace avm {

class LiveFitView {
 public:
  explicit LiveFitView(vtkRenderer* renderer);
  ~LiveFitView();
  void setMesh(vtkPolyData* mesh);
  vtkPolyData* mesh() const;
  vtkActor* actor() const;
  void setVisible(bool visible);
  // Replace the node positions (3*n doubles); n must equal the mesh's node count.
  void updatePoints(const double* xyz, size_t n);
  // Use points (n = the mesh's node count, built on another thread and not modified after)
  // as the mesh's node positions: a pointer swap; the quads and colours stay, so the next
  // render uploads only the vertex buffer.
  void swapPoints(vtkPoints* points);
  // Quad edges drawn or not (the live fit may turn them off: they cost a second pass).
  void setEdgesVisible(bool visible);
  void colorByComponent();
  // values per node (point == true) or per cell; [lo, hi] maps to blue..red.
  void colorByScalars(const std::string& title, const std::vector<double>& values, bool point, double lo, double hi);
  std::string colorTitle() const { return title_; }

 private:
  vtkRenderer* renderer_;
  vtkSmartPointer<vtkPolyData> mesh_;
  vtkSmartPointer<vtkPolyDataMapper> mapper_;
  vtkSmartPointer<vtkActor> actor_;
  vtkSmartPointer<vtkScalarBarActor> bar_;
  std::string title_;
};

}  // namespace avm
