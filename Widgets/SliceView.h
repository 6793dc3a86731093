// One CT slice view (axial, coronal or sagittal) with window/level, the intersection lines of
// every registered surface or mesh with the slice plane, and a slider to move through the
// volume. Without a CT the plane still sweeps the surfaces' bounds. With placement enabled a
// left click reports the LPS point under the cursor on the plane (landmark placement).
#pragma once

#include <QLabel>
#include <QSlider>
#include <QWidget>

#include <vtkSmartPointer.h>
#include <vtkActor.h>
#include <vtkCallbackCommand.h>
#include <vtkCutter.h>
#include <vtkImageActor.h>
#include <vtkMatrix4x4.h>
#include <vtkPlane.h>
#include <vtkRenderer.h>

#include <vector>

#include "VtkView.h"

class vtkGenericOpenGLRenderWindow;
class vtkImageData;
class vtkObject;
class vtkPolyData;

namespace avm {

class SliceView : public QWidget {
  Q_OBJECT
 public:
  enum Axis { Sagittal = 0, Coronal = 1, Axial = 2 };
  SliceView(Axis axis, QWidget* parent = nullptr);
  ~SliceView() override;

  // The CT (scaled index space) and its index-to-LPS matrix; NULL image clears it.
  void setImage(vtkImageData* image, vtkMatrix4x4* indexToWorld);
  // Without a CT: sweep an axis-aligned box (xmin,xmax,ymin,ymax,zmin,zmax) in 0.5 mm steps.
  void setBounds(const double bounds[6]);
  void setWindowLevel(double window, double level);
  // Show the intersection of pd with the slice plane in the colour rgb (0..1); returns an id.
  int addCut(vtkPolyData* pd, const double rgb[3], double lineWidth = 2.0);
  void setCutInput(int id, vtkPolyData* pd);
  void setCutVisible(int id, bool visible);
  // Show ready-made intersection lines for cut id instead of cutting on this (GUI) thread:
  // lines must lie in this view's current plane (see plane()); NULL goes back to the cutter.
  // Moving the slice drops every override (the lines belong to the old plane).
  void setCutLines(int id, vtkPolyData* lines);
  // The lines drawn for cut id now (brought up to date); NULL for a bad id.
  vtkPolyData* cutOutput(int id) const;
  // The current slice plane (LPS origin and unit normal).
  void plane(double origin[3], double normal[3]) const;
  void setSlice(int index);
  // Move to the slice nearest the LPS point p.
  void setSliceThrough(const double p[3]);
  int slice() const { return slider_->value(); }
  void setPlacementEnabled(bool enabled) { placement_ = enabled; }
  void render();
  Axis axis() const { return axis_; }
  vtkRenderer* renderer() const { return renderer_; }
  VtkView* vtkWidget() const { return view_; }
  vtkGenericOpenGLRenderWindow* renderWindow() const;
  // LPS point of the plane under display position (x, y) (VTK display coordinates).
  void displayToPlane(double x, double y, double lps[3]) const;
  // Display position of an LPS point (VTK display coordinates).
  void worldToDisplay(const double lps[3], double display[2]) const;

 signals:
  void pointClicked(double x, double y, double z);
  // The slice moved (slider or setSlice).
  void planeChanged();

 private:
  static void onClick(vtkObject* caller, unsigned long event, void* self, void* data);
  void updatePlane(bool resetCamera);
  // A new volume or bounds: the slider spans its slices and stands on the middle one, the camera is reset.
  void showMiddleSlice();

  Axis axis_;
  int ia_ = 0;  // the voxel axis whose planes this view shows (nearest to the patient axis axis_)
  VtkView* view_;
  QSlider* slider_;
  QLabel* label_;
  vtkSmartPointer<vtkRenderer> renderer_;
  vtkSmartPointer<vtkImageActor> imageActor_;
  vtkSmartPointer<vtkPlane> plane_;
  vtkSmartPointer<vtkMatrix4x4> frame_;  // scaled index space -> LPS
  vtkSmartPointer<vtkCallbackCommand> callback_;
  std::vector<vtkSmartPointer<vtkCutter>> cutters_;
  std::vector<vtkSmartPointer<vtkActor>> cutActors_;
  std::vector<bool> cutOverridden_;
  double spacing_[3] = {1, 1, 1};
  int dims_[3] = {1, 1, 1};
  bool hasImage_ = false;
  bool placement_ = false;
  bool cameraSet_ = false;
};

}  // namespace avm
