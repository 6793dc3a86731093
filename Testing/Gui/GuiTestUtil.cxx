#include "GuiTestUtil.h"

#include "CurveAnnotationWidget.h"
#include "LandmarkPlacementWidget.h"

#include <QVTKOpenGLWindow.h>
#include <vtkCamera.h>
#include <vtkCellPicker.h>
#include <vtkContourWidget.h>
#include <vtkMapper.h>
#include <vtkOrientedGlyphContourRepresentation.h>
#include <vtkProp.h>
#include <vtkPropCollection.h>
#include <vtkIdList.h>
#include <vtkPolyData.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkTriangle.h>

#include <QDir>
#include <QFileInfo>
#include <QListWidget>
#include <QProcess>
#include <QPushButton>
#include <QRadioButton>
#include <QSettings>
#include <QTemporaryDir>
#include <QtTest>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>

namespace avmtest {

EventLoopProbe::EventLoopProbe(std::function<void()> onTick) : onTick_(std::move(onTick)) {
  timer_.setTimerType(Qt::PreciseTimer);
  timer_.setInterval(10);
  QObject::connect(&timer_, &QTimer::timeout, [this] {
    const qint64 now = beat_.nsecsElapsed();
    gapMs_ = std::max(gapMs_, (now - last_) / 1e6);
    last_ = now;
    if (onTick_) onTick_();
  });
}

void EventLoopProbe::start() {
  last_ = 0;
  gapMs_ = 0;
  beat_.start();
  timer_.start();
}


QString shotsDir() {
  QDir().mkpath(AVM_GUI_SHOTS_DIR);
  return AVM_GUI_SHOTS_DIR;
}

// The valve axis of the generated case (the synthetic generator tilts it, so z is not the axis):
// through the hinge centroid along the hinge-plane normal, oriented towards the commissures.
static Point3 gAxisCentre = {0, 0, 0}, gAxis = {0, 0, 1};
static bool gAxisKnown = false;

static void learnValveAxis(const QString& caseDir) {
  gAxisKnown = false;
  const AvmPluginApi* api = nullptr;
  avm::PluginLoader loader;
  if (!loader.load(avm::PluginLoader::defaultModulePath())) return;
  api = loader.api();
  std::map<std::string, Point3> lm;
  for (const auto& kv : readLandmarks(api, QDir(caseDir).filePath("landmarks.mrk.json"))) lm[kv.first] = kv.second;
  for (const char* k : {"H0", "H1", "H2", "C01", "C12", "C20"})
    if (!lm.count(k)) return;
  const Point3 &h0 = lm["H0"], &h1 = lm["H1"], &h2 = lm["H2"];
  Point3 c{}, cc{};
  for (int r = 0; r < 3; ++r) {
    c[r] = (h0[r] + h1[r] + h2[r]) / 3.0;
    cc[r] = (lm["C01"][r] + lm["C12"][r] + lm["C20"][r]) / 3.0;
  }
  const Point3 a = {h1[0] - h0[0], h1[1] - h0[1], h1[2] - h0[2]}, b = {h2[0] - h0[0], h2[1] - h0[1], h2[2] - h0[2]};
  Point3 n = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (!(len > 0)) return;
  const double sign = ((cc[0] - c[0]) * n[0] + (cc[1] - c[1]) * n[1] + (cc[2] - c[2]) * n[2]) < 0 ? -1.0 : 1.0;
  gAxis = {sign * n[0] / len, sign * n[1] / len, sign * n[2] / len};
  gAxisCentre = c;
  gAxisKnown = true;
}

QString generateCase(const QString& dir, int seed) {
  QProcess p;
  p.start(AVM_CLI_PATH, {"synth", "--count", "1", "--seed", QString::number(seed), "--out", dir});
  if (!p.waitForFinished(120000) || p.exitCode() != 0) return QString();
  const QString caseDir = QDir(dir).filePath("case_0000");
  learnValveAxis(caseDir);
  return caseDir;
}

Point3 valveAxis() { return gAxis; }

QWindow* viewWindow(avm::VtkView* view) { return view->embeddedOpenGLWindow(); }

void isolateSettings() {
  static QTemporaryDir dir;  // removed at exit
  if (!dir.isValid()) qFatal("no temporary folder for the viewer's settings");
  QSettings::setPath(QSettings::NativeFormat, QSettings::UserScope, dir.path());
  QSettings::setPath(QSettings::IniFormat, QSettings::UserScope, dir.path());
}

QString settingsFolder() {
  return QFileInfo(QSettings("AorticValveMesher", "avm-viewer").fileName()).absolutePath();
}

const AvmPluginApi* loadModule(avm::PluginLoader* loader) {
  isolateSettings();
  if (!loader->load(avm::PluginLoader::defaultModulePath())) qFatal("%s", loader->error().toLocal8Bit().constData());
  return loader->api();
}

std::vector<Point3> readCurve(const AvmPluginApi* api, const QString& path) {
  std::vector<Point3> out;
  AvmContext* ctx = api->context_create();
  AvmPolyline* line = nullptr;
  if (api->markups_read_curve(ctx, QFile::encodeName(path).constData(), &line) == AVM_OK) {
    const double* x = api->polyline_points(line);
    for (size_t i = 0; i < api->polyline_point_count(line); ++i) out.push_back({x[3 * i], x[3 * i + 1], x[3 * i + 2]});
  }
  api->polyline_destroy(line);
  api->context_destroy(ctx);
  return out;
}

std::vector<std::pair<std::string, Point3>> readLandmarks(const AvmPluginApi* api, const QString& path) {
  std::vector<std::pair<std::string, Point3>> out;
  AvmContext* ctx = api->context_create();
  AvmLandmarks* lm = nullptr;
  if (api->markups_read_landmarks(ctx, QFile::encodeName(path).constData(), &lm) == AVM_OK) {
    for (size_t i = 0; i < api->landmarks_count(lm); ++i) {
      Point3 p;
      const char* label = api->landmarks_get(lm, i, p.data());
      out.emplace_back(label, p);
    }
  }
  api->landmarks_destroy(lm);
  api->context_destroy(ctx);
  return out;
}

Point3 onSurfaceNear(vtkPolyData* surface, const Point3& p, Point3* normal) {
  double q[3] = {p[0], p[1], p[2]};
  const vtkIdType v = surface->FindPoint(q);
  surface->BuildLinks();
  auto cells = vtkSmartPointer<vtkIdList>::New();
  surface->GetPointCells(v, cells);
  double best = 1e300;
  Point3 out = p;
  for (vtkIdType k = 0; k < cells->GetNumberOfIds(); ++k) {
    vtkIdType npts;
    const vtkIdType* ids;
    surface->GetCellPoints(cells->GetId(k), npts, ids);
    if (npts != 3) continue;
    double a[3], b[3], c[3], cen[3], n[3];
    surface->GetPoint(ids[0], a);
    surface->GetPoint(ids[1], b);
    surface->GetPoint(ids[2], c);
    for (int r = 0; r < 3; ++r) cen[r] = (a[r] + b[r] + c[r]) / 3.0;
    const double d = std::pow(cen[0] - p[0], 2) + std::pow(cen[1] - p[1], 2) + std::pow(cen[2] - p[2], 2);
    if (d < best) {
      best = d;
      out = {cen[0], cen[1], cen[2]};
      vtkTriangle::ComputeNormal(a, b, c, n);
      if (normal) *normal = {n[0], n[1], n[2]};
    }
  }
  return out;
}

QPoint worldToWidget(avm::MainWindow* w, const Point3& p) {
  vtkRenderer* r = w->renderer3d();
  r->SetWorldPoint(p[0], p[1], p[2], 1.0);
  r->WorldToDisplay();
  double d[3];
  r->GetDisplayPoint(d);
  const int h = w->view3d()->renderWindow()->GetSize()[1];
  const double dpr = w->view3d()->devicePixelRatioF();
  return QPoint(static_cast<int>(std::lround(d[0] / dpr)), static_cast<int>(std::lround((h - 1 - d[1]) / dpr)));
}

// The 3D camera distance mm from p along n, looking at p (view up: +z, or +x when n is near z).
static void aim(avm::MainWindow* w, const Point3& p, const Point3& n, double distance) {
  vtkCamera* cam = w->renderer3d()->GetActiveCamera();
  cam->SetFocalPoint(p[0], p[1], p[2]);
  cam->SetPosition(p[0] + distance * n[0], p[1] + distance * n[1], p[2] + distance * n[2]);
  const double up[3] = {std::fabs(n[2]) > 0.9 ? 1.0 : 0.0, 0.0, std::fabs(n[2]) > 0.9 ? 0.0 : 1.0};
  cam->SetViewUp(up);
  cam->OrthogonalizeViewUp();
  w->renderer3d()->ResetCameraClippingRange();
}

// Where the node of the last click went, against the point aimed at: a click lands on the
// aimed triangle within about 0.1 mm, unless another part of the valve hides the point from this
// side (a leaflet tip against the wall or another leaflet), when it lands on that part instead.
// A user would look again from elsewhere, and so does the test: delete that node and aim from
// the other side or a tilted direction. Returns the number of clicks that missed.
static int reclickUntilPlaced(avm::MainWindow* w, int curve, size_t before, const Point3& target, const Point3& view) {
  const double toleranceMm = 0.5;
  const Point3 ref = std::fabs(view[2]) < 0.9 ? Point3{0, 0, 1} : Point3{1, 0, 0};
  Point3 u = {view[1] * ref[2] - view[2] * ref[1], view[2] * ref[0] - view[0] * ref[2], view[0] * ref[1] - view[1] * ref[0]};
  const double ul = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
  u = {u[0] / ul, u[1] / ul, u[2] / ul};
  const Point3 v = {view[1] * u[2] - view[2] * u[1], view[2] * u[0] - view[0] * u[2], view[0] * u[1] - view[1] * u[0]};
  const double tilts[][3] = {{-1, 0, 0}, {1, 0.8, 0}, {1, -0.8, 0}, {1, 0, 0.8}, {1, 0, -0.8}, {-1, 0.8, 0}, {-1, -0.8, 0}};
  int missed = 0;
  for (const auto& t : tilts) {
    const std::vector<Point3>& nodes = w->model()->curve(curve).nodes;
    if (nodes.size() != before + 1) break;  // no node added (reported by the caller's checks)
    const Point3& got = nodes.back();
    const double dx = got[0] - target[0], dy = got[1] - target[1], dz = got[2] - target[2];
    if (std::sqrt(dx * dx + dy * dy + dz * dz) <= toleranceMm) break;
    ++missed;
    // Delete while drawing removes the curve's last node (the contour widget's binding; the Undo
    // button would leave the widget's definition mode). Key as X11 delivers it: text DEL, count 1.
    QTest::sendKeyEvent(QTest::Click, viewWindow(w->view3d()), Qt::Key_Delete, QString(QChar(0x7f)), Qt::NoModifier, 1);
    QCoreApplication::processEvents();
    if (w->model()->curve(curve).nodes.size() != before) break;
    Point3 d = {t[0] * view[0] + t[1] * u[0] + t[2] * v[0], t[0] * view[1] + t[1] * u[1] + t[2] * v[1],
                t[0] * view[2] + t[1] * u[2] + t[2] * v[2]};
    const double dl = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    d = {d[0] / dl, d[1] / dl, d[2] / dl};
    clickWorldPoint(w, target, d, 20.0);
  }
  return missed;
}

// First node of the curve being drawn (read from the widget's representation via the model is
// not possible mid-definition, so use the nodes committed so far).
static Point3 firstNodeOf(avm::MainWindow* w) {
  const int i = w->curveWidget()->activeCurve();
  const auto& nodes = w->model()->curve(i).nodes;
  return nodes.empty() ? Point3{0, 0, 0} : nodes.front();
}

static void dumpNanBounds(vtkRenderer* r) {
  double cr[2];
  r->GetActiveCamera()->GetClippingRange(cr);
  if (std::isfinite(cr[0]) && std::isfinite(cr[1])) return;
  vtkPropCollection* props = r->GetViewProps();
  props->InitTraversal();
  while (vtkProp* p = props->GetNextProp()) {
    const double* b = p->GetBounds();
    if (!p->GetVisibility() || !b) continue;
    bool bad = false;
    for (int k = 0; k < 6; ++k) bad |= !std::isfinite(b[k]);
    if (bad) std::fprintf(stderr, "NaN-bounds prop %s %p\n", p->GetClassName(), static_cast<void*>(p));
  }
}

QPoint clickWorldPoint(avm::MainWindow* w, const Point3& p, const Point3& n, double distance, Qt::MouseButton button) {
  aim(w, p, n, distance);
  if (std::getenv("AVM_GUI_DEBUG")) dumpNanBounds(w->renderer3d());
  w->view3d()->renderWindow()->Render();
  const QPoint at = worldToWidget(w, p);
  QTest::mouseMove(viewWindow(w->view3d()), at);
  QTest::mouseClick(viewWindow(w->view3d()), button, Qt::NoModifier, at);
  QCoreApplication::processEvents();
  return at;
}

void clickRow(QListWidget* list, int row) {
  list->scrollToItem(list->item(row));
  const QRect r = list->visualItemRect(list->item(row));
  QTest::mouseClick(list->viewport(), Qt::LeftButton, Qt::NoModifier, r.center());
}

Point3 wallOutward(avm::MainWindow* w, const Point3& p) {
  // away from the valve axis (learnt from the generated case; else the wall's box centre along z)
  Point3 c = gAxisCentre, ax = gAxis;
  if (!gAxisKnown) {
    double b[6];
    w->surfacePolyData(AVM_COMPONENT_WALL)->GetBounds(b);
    c = {0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5])};
    ax = {0, 0, 1};
  }
  Point3 r = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
  const double along = r[0] * ax[0] + r[1] * ax[1] + r[2] * ax[2];
  for (int k = 0; k < 3; ++k) r[k] -= along * ax[k];
  const double len = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  return {r[0] / len, r[1] / len, r[2] / len};
}

static Point3 orient(Point3 n, const Point3& toward) {
  const double d = n[0] * toward[0] + n[1] * toward[1] + n[2] * toward[2];
  if (d < 0) n = {-n[0], -n[1], -n[2]};
  return n;
}

void annotateCase(avm::MainWindow* w, const QString& caseDir, int clicksPerCurve) {
  const AvmPluginApi* api = w->api();
  QTest::mouseClick(w->findChild<QRadioButton*>("modeCurves"), Qt::LeftButton);
  avm::CurveAnnotationWidget* cw = w->curveWidget();
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
    clickRow(cw->list(), i);
    QCOMPARE(cw->activeCurve(), i);
    const std::vector<Point3> truth = readCurve(api, QDir(caseDir).filePath(QString(api->fit_curve_name(i)) + ".mrk.json"));
    QVERIFY(truth.size() >= 4);
    const int comp = avm::AnnotationModel::curveComponent(i);
    const bool closed = avm::AnnotationModel::curveClosed(i);
    for (int k = 0; k < clicksPerCurve; ++k) {
      const size_t idx = closed ? (truth.size() * static_cast<size_t>(k)) / static_cast<size_t>(clicksPerCurve)
                                : ((truth.size() - 1) * static_cast<size_t>(k)) / static_cast<size_t>(clicksPerCurve - 1);
      Point3 n;
      const Point3 target = onSurfaceNear(w->surfacePolyData(comp), truth[idx], &n);
      if (comp == AVM_COMPONENT_WALL) n = orient(n, wallOutward(w, target));
      // A click within the contour widget's pixel tolerance of the first node closes the curve
      // (as a user closing a loop would): tilt the view until the first node is elsewhere.
      const std::vector<Point3>& placed = w->model()->curve(i).nodes;
      (void)placed;
      vtkPolyData* surf = w->surfacePolyData(comp);
      (void)surf;
      Point3 view = n;
      if (k > 1) {
        const Point3 first = firstNodeOf(w);
        // tilt around the valve axis (t = axis x n), lifting a little along the axis
        const Point3 ax = gAxis;
        Point3 t = {ax[1] * n[2] - ax[2] * n[1], ax[2] * n[0] - ax[0] * n[2], ax[0] * n[1] - ax[1] * n[0]};
        const double tl = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
        if (tl > 1e-9) t = {t[0] / tl, t[1] / tl, t[2] / tl};
        for (double tilt : {0.0, 0.7, -0.7, 1.4, -1.4}) {
          const double lift = 0.3 * std::fabs(tilt);
          Point3 v = {n[0] + tilt * t[0] + lift * ax[0], n[1] + tilt * t[1] + lift * ax[1], n[2] + tilt * t[2] + lift * ax[2]};
          const double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
          v = {v[0] / len, v[1] / len, v[2] / len};
          aim(w, target, v, 20.0);
          const QPoint a = worldToWidget(w, target), b = worldToWidget(w, first);
          view = v;
          if ((a - b).manhattanLength() > 30) break;
        }
      }
      const size_t before = w->model()->curve(i).nodes.size();
      const QPoint at = clickWorldPoint(w, target, view, 20.0);
      const int missed = reclickUntilPlaced(w, i, before, target, view);
      if (missed) std::printf("ANNOTATE: curve %d click %d: %d click(s) landed off the aimed point, deleted and re-aimed\n", i, k, missed);
      {
        const std::vector<Point3>& nodes = w->model()->curve(i).nodes;
        const double off = nodes.size() == before + 1 ? std::sqrt(std::pow(nodes.back()[0] - target[0], 2) +
                                                                 std::pow(nodes.back()[1] - target[1], 2) +
                                                                 std::pow(nodes.back()[2] - target[2], 2))
                                                       : -1.0;
        QVERIFY2(off >= 0.0 && off <= 0.5, qPrintable(QString("curve %1 click %2: node %3 mm from the aimed point")
                                                          .arg(i).arg(k).arg(off)));
      }
      if (std::getenv("AVM_GUI_DEBUG")) {
        vtkOrientedGlyphContourRepresentation* rep = cw->representation();
        for (int q = 0; q < rep->GetNumberOfNodes(); ++q) {
          double p[3];
          rep->GetNthNodeWorldPosition(q, p);
          if (!std::isfinite(p[0] + p[1] + p[2])) std::fprintf(stderr, "curve %d click %d: node %d NaN\n", i, k, q);
          for (int m = 0; m < rep->GetNumberOfIntermediatePoints(q); ++m) {
            rep->GetIntermediatePointWorldPosition(q, m, p);
            if (!std::isfinite(p[0] + p[1] + p[2])) { std::fprintf(stderr, "curve %d click %d: node %d intermediate %d/%d NaN\n", i, k, q, m, rep->GetNumberOfIntermediatePoints(q)); break; }
          }
        }
        const double* b = rep->GetBounds();
        if (b && !std::isfinite(b[0] + b[1] + b[2] + b[3] + b[4] + b[5])) std::fprintf(stderr, "curve %d click %d: rep bounds NaN (%d nodes)\n", i, k, rep->GetNumberOfNodes());
      }
      if (w->model()->curve(i).nodes.size() == before && std::getenv("AVM_GUI_DEBUG")) {
        const int h = w->view3d()->renderWindow()->GetSize()[1];
        const double dpr = w->view3d()->devicePixelRatioF();
        auto picker = vtkSmartPointer<vtkCellPicker>::New();
        picker->SetTolerance(0.005);
        const int hit = picker->Pick(at.x() * dpr, h - 1 - at.y() * dpr, 0, w->renderer3d());
        int which = -1;
        if (hit && picker->GetDataSet())
          for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
            if (picker->GetDataSet() == w->surfacePolyData(c)) which = c;
        double pp[3];
        picker->GetPickPosition(pp);
        std::fprintf(stderr, "curve %d click %d: no node; widget state %d, rep nodes ?, first pick hit %d comp %d (target %d) at %.2f %.2f %.2f target %.2f %.2f %.2f\n",
                     i, k, cw->contourWidget()->GetWidgetState(), hit, which, comp, pp[0], pp[1], pp[2], target[0], target[1], target[2]);
        vtkCamera* cam = w->renderer3d()->GetActiveCamera();
        double cp[3], fp[3], cr[2];
        cam->GetPosition(cp); cam->GetFocalPoint(fp); cam->GetClippingRange(cr);
        std::fprintf(stderr, "   at %d %d size %d %d dpr %.1f cam %.2f %.2f %.2f -> %.2f %.2f %.2f clip %.3f %.3f view %.2f %.2f %.2f n %.2f %.2f %.2f\n", at.x(), at.y(),
                     w->view3d()->renderWindow()->GetSize()[0], h, dpr, cp[0], cp[1], cp[2], fp[0], fp[1], fp[2], cr[0], cr[1], view[0], view[1], view[2], n[0], n[1], n[2]);
      }
    }
    QTest::mouseClick(cw->finishButton(), Qt::LeftButton);
    QVERIFY2(static_cast<int>(w->model()->curve(i).nodes.size()) == clicksPerCurve,
             qPrintable(QString("curve %1: %2 nodes after %3 clicks").arg(i).arg(w->model()->curve(i).nodes.size()).arg(clicksPerCurve)));
    QVERIFY(w->model()->curveDone(i));
    QVERIFY(w->model()->curve(i).path.size() > static_cast<size_t>(clicksPerCurve));
  }
  QTest::mouseClick(w->findChild<QRadioButton*>("modeLandmarks"), Qt::LeftButton);
  const auto lms = readLandmarks(api, QDir(caseDir).filePath("landmarks.mrk.json"));
  QCOMPARE(static_cast<int>(lms.size()), 6);
  for (const auto& lm : lms) {
    int row = -1;
    for (int k = 0; k < 6; ++k)
      if (lm.first == avm::AnnotationModel::landmarkLabel(k)) row = k;
    QVERIFY(row >= 0);
    clickRow(w->landmarkWidget()->list(), row);
    // from inside the root, looking out at the wall where the landmark sits
    Point3 n;
    const Point3 target = onSurfaceNear(w->surfacePolyData(AVM_COMPONENT_WALL), lm.second, &n);
    const Point3 out = wallOutward(w, target);
    clickWorldPoint(w, target, {-out[0], -out[1], -out[2]}, 4.0);
    auto it = w->model()->state().landmarks.find(lm.first);
    QVERIFY2(it != w->model()->state().landmarks.end(), lm.first.c_str());
    const double err = std::sqrt(std::pow(it->second[0] - lm.second[0], 2) + std::pow(it->second[1] - lm.second[1], 2) +
                                 std::pow(it->second[2] - lm.second[2], 2));
    QVERIFY2(err < 2.0, qPrintable(QString("%1 placed %2 mm from its true position").arg(lm.first.c_str()).arg(err)));
  }
  QTest::mouseClick(w->findChild<QRadioButton*>("modeView"), Qt::LeftButton);
}

}  // namespace avmtest
