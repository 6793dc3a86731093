// Helpers shared by the GUI tests: a generated case, the loaded module, and clicks at the
// screen position of known world points (the camera is first aimed at the point).
#pragma once

#include "MainWindow.h"
#include "Panels/AnnotationPanel.h"
#include "Panels/ExportPanel.h"
#include "Panels/FittingPanel.h"
#include "Panels/InferencePanel.h"
#include "Panels/InputsPanel.h"
#include "PluginLoader.h"

#include <QElapsedTimer>
#include <QListWidget>
#include <QTimer>
#include <QWindow>
#include <QString>

#include <array>
#include <functional>
#include <vector>

namespace avmtest {

using avm::Point3;

// A 10 ms precise timer for measuring event-loop stalls: maxGapMs() is the longest time between
// two of its ticks (or from start() to the first) while it ran; onTick runs at every tick.
class EventLoopProbe {
 public:
  explicit EventLoopProbe(std::function<void()> onTick = {});
  void start();
  void stop() { timer_.stop(); }
  double maxGapMs() const { return gapMs_; }

 private:
  QTimer timer_;
  QElapsedTimer beat_;
  qint64 last_ = 0;
  double gapMs_ = 0;
  std::function<void()> onTick_;
};

// Generate one synthetic case with `avm synth --seed seed` under dir; returns the case folder
// ("" on failure). Also learns the case's valve axis (hinge-plane normal) for wallOutward().
QString generateCase(const QString& dir, int seed = 1);
// Unit valve axis (inflow to outflow) of the last generated case.
Point3 valveAxis();
// Point the viewer's settings (QSettings, user scope) at a fresh temporary folder for this
// process, so that tests neither read nor change the user's own; loadModule() calls it.
void isolateSettings();
// The folder the viewer's settings file is in now (the temporary one after isolateSettings()).
QString settingsFolder();
// Load the real logic module (aborts the test on failure); isolates the settings first.
const AvmPluginApi* loadModule(avm::PluginLoader* loader);
// Points of a curve file / landmarks file (through the module).
std::vector<Point3> readCurve(const AvmPluginApi* api, const QString& path);
std::vector<std::pair<std::string, Point3>> readLandmarks(const AvmPluginApi* api, const QString& path);
// A point strictly inside a surface triangle next to p (so a click cannot miss the mesh), and
// that triangle's unit normal, oriented away from `inside` when given.
Point3 onSurfaceNear(vtkPolyData* surface, const Point3& p, Point3* normal);
// Aim the 3D camera at p from direction n (distance d mm) and click there with QTest.
// Returns the Qt widget position clicked.
QPoint clickWorldPoint(avm::MainWindow* w, const Point3& p, const Point3& n, double distance,
                       Qt::MouseButton button = Qt::LeftButton);
// Widget position of a world point in the 3D view with the current camera.
QPoint worldToWidget(avm::MainWindow* w, const Point3& p);
// Click a list row / a button the way a user does.
void clickRow(QListWidget* list, int row);
// Outward direction of the wall at p (away from the valve axis through the rim centroids).
Point3 wallOutward(avm::MainWindow* w, const Point3& p);
// Draw every boundary curve (n clicks each) and place every landmark by clicking known points.
void annotateCase(avm::MainWindow* w, const QString& caseDir, int clicksPerCurve);
QString shotsDir();
// Where input to a VTK view goes: its native OpenGL window (as the window system delivers a
// user's clicks; the container widget does not pass QTest events on to VTK).
QWindow* viewWindow(avm::VtkView* view);

}  // namespace avmtest
