// The real viewer window driven by QTest: load a generated case, draw all eight boundary
// curves and the six landmarks by clicking known surface points, undo/redo/delete, save and
// reload the annotations, run the live fit (redraws, event-loop stalls, mesh quality), colour
// the result, cancel a fit, export. Screenshots go to <build>/Testing/screenshots.
#include "GuiTestUtil.h"

#include "CurveAnnotationWidget.h"
#include "LiveFitView.h"
#include "SliceView.h"

#include <QVTKOpenGLNativeWidget.h>
#include <vtkOpenGLRenderWindow.h>
#include <vtkRenderWindow.h>

#include <QApplication>
#include <QImage>
#include <QWindow>
#include <QProgressBar>
#include <QPushButton>
#include <QRadioButton>
#include <vtkCamera.h>
#include <vtkRenderer.h>
#include <QSurfaceFormat>
#include <QTableWidget>
#include <QTemporaryDir>
#include <QtTest>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>
#include <vtkActor.h>
#include <vtkProperty.h>

using namespace avmtest;

struct EventStats {
  bool on = false;
  double maxWallMs = 0, maxCpuMs = 0;
  int count = 0, over100Wall = 0, over100Cpu = 0;
};
static EventStats gEventStats;

static double threadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

class TestViewerGui : public QObject {
  Q_OBJECT
  QTemporaryDir tmp_;
  avm::PluginLoader loader_;
  const AvmPluginApi* api_ = nullptr;
  avm::MainWindow* w_ = nullptr;
  QString case_;

  // A half-size copy for the README (Resources/UI/screenshots).
  static void smallCopy(const QString& name) {
    QImage(shotsDir() + "/" + name + ".png").scaledToWidth(750, Qt::SmoothTransformation).save(shotsDir() + "/" + name + "_small.png");
  }

  // Camera on the valve (the wall's bounds) rather than on everything, which includes the ROI box.
  void frameValve() {
    double b[6];
    w_->surfacePolyData(AVM_COMPONENT_WALL)->GetBounds(b);
    w_->renderer3d()->ResetCamera(b);
    w_->renderer3d()->GetActiveCamera()->Zoom(1.15);
    w_->renderer3d()->ResetCameraClippingRange();
  }

  // Does the fitted mesh meet the fit's guarantees (avm_fit.h: no inverted quad, no corner folded
  // against its node's area-weighted normal by a sine below 0.05, >= 99 % of quads with corner
  // angles in [30, 150] deg, median edge ratio <= 1.5 per component)? Then the solid is owed.
  bool fitMeetsGuarantees(std::string* why) {
    const AvmQuadMesh* m = w_->scene()->currentMesh();
    const size_t nv = api_->quadmesh_point_count(m), nq = api_->quadmesh_quad_count(m);
    const double* x = api_->quadmesh_points(m);
    const int32_t* q = api_->quadmesh_quads(m);
    const int32_t* comp = api_->quadmesh_components(m);
    auto sub = [&](int a, int b, int d) { return x[3 * a + d] - x[3 * b + d]; };
    std::vector<double> n(3 * nv, 0.0), cq(3 * nq);
    for (size_t c = 0; c < nq; ++c) {
      const int32_t* v = q + 4 * c;
      for (int d = 0; d < 3; ++d)
        cq[3 * c + d] = sub(v[2], v[0], (d + 1) % 3) * sub(v[3], v[1], (d + 2) % 3) -
                        sub(v[2], v[0], (d + 2) % 3) * sub(v[3], v[1], (d + 1) % 3);
      for (int k = 0; k < 4; ++k)
        for (int d = 0; d < 3; ++d) n[3 * v[k] + d] += cq[3 * c + d];
    }
    size_t inverted = 0, folded = 0, inRange = 0;
    std::vector<std::vector<double>> ratio(AVM_COMPONENT_COUNT);
    for (size_t c = 0; c < nq; ++c) {
      const int32_t* v = q + 4 * c;
      bool inv = false, fold = false, angles = true;
      double lmin = 1e300, lmax = 0;
      for (int k = 0; k < 4; ++k) {
        const int o = v[k], a = v[(k + 1) % 4], b = v[(k + 3) % 4];
        double e1[3], e2[3], cr[3];
        for (int d = 0; d < 3; ++d) e1[d] = sub(a, o, d), e2[d] = sub(b, o, d);
        for (int d = 0; d < 3; ++d) cr[d] = e1[(d + 1) % 3] * e2[(d + 2) % 3] - e1[(d + 2) % 3] * e2[(d + 1) % 3];
        const double l1 = std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
        const double l2 = std::sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]);
        const double* nn = n.data() + 3 * o;
        const double ln = std::sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]);
        const double* nc = cq.data() + 3 * c;
        const double lc = std::sqrt(nc[0] * nc[0] + nc[1] * nc[1] + nc[2] * nc[2]);
        inv |= !((cr[0] * nc[0] + cr[1] * nc[1] + cr[2] * nc[2]) / (l1 * l2 * lc) > 0);
        fold |= !((cr[0] * nn[0] + cr[1] * nn[1] + cr[2] * nn[2]) / (l1 * l2 * ln) >= 0.05);
        const double deg = std::acos(std::max(-1.0, std::min(1.0, (e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2]) / (l1 * l2)))) * 180 / M_PI;
        angles &= deg >= 30 && deg <= 150;
        lmin = std::min(lmin, l1), lmax = std::max(lmax, l1);
      }
      inverted += inv, folded += fold, inRange += angles;
      if (comp[c] >= 0 && comp[c] < AVM_COMPONENT_COUNT) ratio[comp[c]].push_back(lmax / lmin);
    }
    bool aspect = true;
    for (auto& r : ratio)
      if (!r.empty()) {
        std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
        aspect &= r[r.size() / 2] <= 1.5;
      }
    *why = QString("%1 inverted, %2 folded, %3 % of quads in [30, 150] deg, median edge ratios %4")
               .arg(inverted).arg(folded).arg(100.0 * inRange / nq, 0, 'f', 2).arg(aspect ? "<= 1.5" : "> 1.5 somewhere")
               .toStdString();
    return inverted == 0 && folded == 0 && inRange >= 0.99 * nq && aspect;
  }

  bool waitFit(int ms) {
    QElapsedTimer t;
    t.start();
    while (w_->fitting()->fitRunning() && t.elapsed() < ms) QTest::qWait(20);
    return !w_->fitting()->fitRunning();
  }

  // Start an FE export and run the event loop until it has finished (false on a timeout or
  // when it did not start); *maxGapMs: the longest gap between the ticks of a 10 ms timer
  // meanwhile (the export runs in a worker thread: the GUI must not stall for it).
  bool exportAndWait(const QString& path, bool solid, double* maxGapMs) {
    EventLoopProbe probe;
    probe.start();
    if (!w_->exportPanel()->exportFe(path, solid)) return false;
    QElapsedTimer t;
    t.start();
    while (w_->exportPanel()->feExportBusy() && t.elapsed() < 120000) QTest::qWait(5);
    *maxGapMs = probe.maxGapMs();
    return !w_->exportPanel()->feExportBusy();
  }

 private slots:
  void initTestCase() {
    api_ = loadModule(&loader_);
    case_ = generateCase(tmp_.filePath("cohort"));
    QVERIFY(!case_.isEmpty());
    w_ = new avm::MainWindow(api_, loader_.path());
    w_->annotation()->setAutosaveDirectory(tmp_.filePath("autosave"));
    w_->resize(1500, 950);
    w_->show();
    QVERIFY(QTest::qWaitForWindowExposed(w_));
    QVERIFY2(w_->inputs()->openCase(case_), qPrintable(w_->scene()->lastError()));
    QTest::qWait(100);
  }

  void annotateByClicking() {
    annotateCase(w_, case_, 10);
    QVERIFY(w_->model()->allDone());
    frameValve();
    w_->scene()->renderAll();
    QVERIFY(w_->exportPanel()->saveScreenshot(shotsDir() + "/viewer_annotated.png"));
    smallCopy("viewer_annotated");
  }

  void undoRedoDelete() {
    avm::AnnotationModel* m = w_->model();
    const avm::AnnotationState before = m->state();
    QTest::mouseClick(w_->findChild<QRadioButton*>("modeCurves"), Qt::LeftButton);
    clickRow(w_->curveWidget()->list(), AVM_FIT_CURVE_FREE_EDGE0);
    // Delete: hover the 4th node and press Delete
    const avm::Point3 node = m->curve(AVM_FIT_CURVE_FREE_EDGE0).nodes[3];
    avm::Point3 n;
    onSurfaceNear(w_->surfacePolyData(AVM_COMPONENT_LEAFLET0), node, &n);
    vtkCamera* cam = w_->renderer3d()->GetActiveCamera();
    cam->SetFocalPoint(node[0], node[1], node[2]);
    cam->SetPosition(node[0] + 20 * n[0], node[1] + 20 * n[1], node[2] + 20 * n[2]);
    w_->renderer3d()->ResetCameraClippingRange();
    w_->view3d()->renderWindow()->Render();
    const QPoint at = worldToWidget(w_, node);
    QTest::mouseMove(viewWindow(w_->view3d()), at + QPoint(1, 0));
    QTest::mouseMove(viewWindow(w_->view3d()), at);
    // The Delete key as X11 delivers it: text DEL (VTK's contour widget binds key code 127),
    // repeat count 1. (Qt 5.15's QTest passes the `delay` argument of a QWindow key event on as
    // the event's count, so the delay must be 1 here: the default -1 arrives as count 65535,
    // which the widget's binding for a single press does not match.)
    QTest::sendKeyEvent(QTest::Click, viewWindow(w_->view3d()), Qt::Key_Delete, QString(QChar(0x7f)), Qt::NoModifier, 1);
    QCoreApplication::processEvents();
    const size_t afterDelete = m->curve(AVM_FIT_CURVE_FREE_EDGE0).nodes.size();
    QCOMPARE(afterDelete, before.curves[AVM_FIT_CURVE_FREE_EDGE0].nodes.size() - 1);
    QTest::mouseClick(w_->findChild<QPushButton*>("undo"), Qt::LeftButton);
    if (std::getenv("AVM_GUI_DEBUG")) {
      for (int c = 0; c < AVM_FIT_CURVE_COUNT; ++c)
        if (!(m->curve(c) == before.curves[static_cast<size_t>(c)]))
          std::printf("UNDO: curve %d differs: %zu nodes now, %zu before\n", c, m->curve(c).nodes.size(), before.curves[static_cast<size_t>(c)].nodes.size());
      if (m->state().landmarks != before.landmarks) std::printf("UNDO: landmarks differ\n");
      std::fflush(stdout);
    }
    QVERIFY(m->state() == before);
    QTest::mouseClick(w_->findChild<QPushButton*>("redo"), Qt::LeftButton);
    QCOMPARE(m->curve(AVM_FIT_CURVE_FREE_EDGE0).nodes.size(), afterDelete);
    // Ctrl+Z is a window shortcut: it fires only in the active window (Xvfb has no window
    // manager to activate it).
    w_->activateWindow();
    w_->windowHandle()->requestActivate();
    QVERIFY(QTest::qWaitForWindowActive(w_));
    QTest::keyClick(w_, Qt::Key_Z, Qt::ControlModifier);  // Ctrl+Z
    QVERIFY(m->state() == before);
    QTest::mouseClick(w_->findChild<QRadioButton*>("modeView"), Qt::LeftButton);
  }

  void saveAndReloadIdentically() {
    const QString dir = tmp_.filePath("saved");
    QVERIFY(w_->annotation()->saveAnnotations(dir));
    avm::AnnotationModel other(api_);
    QString err;
    QVERIFY2(other.load(dir, &err), qPrintable(err));
    QVERIFY(other.state() == w_->model()->state());  // every node and landmark, bit for bit
    // the autosave holds the same
    avm::AnnotationModel autosaved(api_);
    QVERIFY2(autosaved.load(tmp_.filePath("autosave"), &err), qPrintable(err));
    QVERIFY(autosaved.state() == w_->model()->state());
    // A copy beside the screenshots: the curves and landmarks as clicked in the GUI (the case is
    // `avm synth --count 1 --seed 1`), to reproduce the GUI's fit outside it.
    const QString keep = QDir(shotsDir()).filePath("../viewer_gui_annotations");
    QVERIFY(w_->annotation()->saveAnnotations(keep));
    // and the dense surface paths the fit receives (what the widget drew between the clicks)
    QDir().mkpath(keep + "/paths");
    AvmContext* ctx = api_->context_create();
    for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
      const avm::CurveAnnotation& c = w_->model()->curve(i);
      std::vector<double> xyz;
      for (const avm::Point3& p : c.path) xyz.insert(xyz.end(), p.begin(), p.end());
      AvmPolyline* line = api_->polyline_create(ctx, api_->fit_curve_name(i), c.path.size(), xyz.data(),
                                                avm::AnnotationModel::curveClosed(i) ? 1 : 0);
      QVERIFY(line);
      const QByteArray file = QFile::encodeName(keep + "/paths/" + api_->fit_curve_name(i) + ".mrk.json");
      QCOMPARE(api_->markups_write_curve(ctx, line, file.constData()), AVM_OK);
      api_->polyline_destroy(line);
    }
    api_->context_destroy(ctx);
  }

  void liveFit() {
    if (std::getenv("AVM_GUI_DEBUG")) {
      QElapsedTimer t;
      for (int rep = 0; rep < 2; ++rep) {
        t.start();
        w_->view3d()->renderWindow()->Render();
        const double a = t.nsecsElapsed() / 1e6;
        std::vector<double> sl;
        for (int k = 0; k < 3; ++k) {
          t.start();
          w_->findChildren<avm::SliceView*>()[k]->render();
          sl.push_back(t.nsecsElapsed() / 1e6);
        }
        w_->scene()->surfaceActor(AVM_COMPONENT_WALL)->GetProperty()->SetOpacity(rep == 0 ? 1.0 : 0.45);
        std::printf("RENDER: 3D %.1f ms, slices %.1f %.1f %.1f ms\n", a, sl[0], sl[1], sl[2]);
      }
      t.start();
      w_->view3d()->renderWindow()->Render();
      std::printf("RENDER: 3D opaque wall %.1f ms\n", t.nsecsElapsed() / 1e6);
      w_->scene()->surfaceActor(AVM_COMPONENT_WALL)->GetProperty()->SetOpacity(0.45);
      for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
        std::printf("RENDER: surface %d: %lld cells\n", c, static_cast<long long>(w_->surfacePolyData(c)->GetNumberOfCells()));
        w_->scene()->surfaceActor(c)->VisibilityOff();
      }
      t.start();
      w_->view3d()->renderWindow()->Render();
      std::printf("RENDER: 3D no surfaces %.1f ms\n", t.nsecsElapsed() / 1e6);
      w_->view3d()->renderWindow()->Render();
      t.start();
      w_->view3d()->renderWindow()->Render();
      std::printf("RENDER: 3D no surfaces again %.1f ms\n", t.nsecsElapsed() / 1e6);
      for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) w_->scene()->surfaceActor(c)->VisibilityOn();
      w_->view3d()->renderWindow()->Render();
      t.start();
      w_->view3d()->renderWindow()->Render();
      std::printf("RENDER: 3D all again %.1f ms\n", t.nsecsElapsed() / 1e6);
      std::fflush(stdout);
    }
    // the valve fills the 3D view, as a user watching the fit would have it (the cost of a redraw
    // with software OpenGL grows with the pixels the surfaces cover)
    frameValve();
    gEventStats = EventStats();
    gEventStats.on = true;
    QTest::mouseClick(w_->findChild<QPushButton*>("runFit"), Qt::LeftButton);
    QVERIFY(w_->fitting()->fitRunning());
    // Nothing else happens in the GUI during this fit (the mid-fit screenshot is taken in the
    // cancel run: grabbing the window is itself a long GUI-thread job).
    QVERIFY(waitFit(90000));
    gEventStats.on = false;
    const avm::FitRunStats s = w_->fitting()->lastFitStats();
    std::vector<double> gaps = s.gapsMs;
    std::sort(gaps.begin(), gaps.end());
    auto pct = [&gaps](double q) { return gaps.empty() ? 0.0 : gaps[std::min(gaps.size() - 1, static_cast<size_t>(q * gaps.size()))]; };
    size_t over100 = 0;
    for (double g : gaps) over100 += g > 100.0 ? 1 : 0;
    std::printf("FIT: status %d, %.2f s, %d callbacks, %d frames prepared (longest %.1f ms in the worker), %d frames drawn, "
                "%d 3D renders, longest drawing step %.1f ms, mean frame %.1f ms, start %.1f ms, finish %.1f ms\n",
                s.status, s.seconds, s.callbacks, s.framesPrepared, s.maxPrepareMs, s.framesDrawn, s.renders3d, s.maxFrameMs,
                s.meanFrameMs, s.startMs, s.finishMs);
    std::printf("FINAL: redraw steps %.1f ms (3D, result over decimated surfaces), %.1f ms (3D, full surfaces), %.1f ms "
                "(slices); GUI-thread CPU %.1f, %.1f, %.1f ms\n",
                s.finalDrawMs[0], s.finalDrawMs[1], s.finalDrawMs[2], s.finalDrawCpuMs[0], s.finalDrawCpuMs[1], s.finalDrawCpuMs[2]);
    std::printf("STALL: %zu heartbeat gaps (10 ms timer): median %.1f, p90 %.1f, p99 %.1f, max %.1f ms; %zu gaps over 100 ms\n",
                gaps.size(), pct(0.5), pct(0.9), pct(0.99), s.maxStallMs, over100);
    {
      // where the longest gaps fell: time since the Run click at the gap's end (the fit's result
      // arrived at s.seconds)
      std::vector<std::pair<double, double>> at;  // (gap, end time)
      double t = 0;
      for (double g : s.gapsMs) at.emplace_back(g, t += g);
      std::sort(at.begin(), at.end(), [](const std::pair<double, double>& a, const std::pair<double, double>& b) { return a.first > b.first; });
      std::printf("STALL: longest gaps (ms, ending at s after Run; result at %.2f s):", s.seconds);
      for (size_t k = 0; k < std::min<size_t>(5, at.size()); ++k) std::printf(" %.1f @ %.2f", at[k].first, at[k].second / 1e3);
      std::printf("\n");
    }
    std::printf("EVENTS: %d dispatched during the fit; longest %.1f ms wall, longest %.1f ms GUI-thread CPU; "
                "%d over 100 ms wall, %d over 100 ms CPU (LP_NUM_THREADS=%s)\n",
                gEventStats.count, gEventStats.maxWallMs, gEventStats.maxCpuMs, gEventStats.over100Wall,
                gEventStats.over100Cpu, std::getenv("LP_NUM_THREADS") ? std::getenv("LP_NUM_THREADS") : "unset");
    std::fflush(stdout);
    QVERIFY2(s.status == AVM_OK, qPrintable(s.message));
    const AvmQuadMesh* mesh = w_->scene()->currentMesh();
    QVERIFY(mesh);
    // The fitting issue's quality bars, through the module's Verdict functions.
    const size_t nq = api_->quadmesh_quad_count(mesh);
    std::vector<double> sj(nq), minAngle(nq), aspect(nq);
    AvmContext* ctx = api_->context_create();
    QCOMPARE(api_->quad_quality(ctx, mesh, AVM_QUAD_SCALED_JACOBIAN, sj.data()), AVM_OK);
    QCOMPARE(api_->quad_quality(ctx, mesh, AVM_QUAD_MIN_ANGLE, minAngle.data()), AVM_OK);
    QCOMPARE(api_->quad_quality(ctx, mesh, AVM_QUAD_ASPECT_RATIO, aspect.data()), AVM_OK);
    api_->context_destroy(ctx);
    QVERIFY(nq > 0);
    double minSj = 1e300;
    size_t inverted = 0, angleOk = 0;
    for (size_t q = 0; q < nq; ++q) {
      minSj = std::min(minSj, sj[q]);
      inverted += sj[q] <= 0.0 ? 1 : 0;
      angleOk += minAngle[q] >= 30.0 ? 1 : 0;
    }
    std::vector<double> ar = aspect;
    std::nth_element(ar.begin(), ar.begin() + static_cast<std::ptrdiff_t>(nq / 2), ar.end());
    const double medianAspect = ar[nq / 2];
    const double angleOkPct = 100.0 * static_cast<double>(angleOk) / static_cast<double>(nq);
    std::printf("FIT: %zu quads: %zu inverted (min scaled Jacobian %.3f), %.2f%% with min angle >= 30 deg, median aspect "
                "ratio %.3f; metrics table: chamfer %s mm, inverted %s\n",
                nq, inverted, minSj, angleOkPct, medianAspect, qPrintable(w_->fitting()->metricsTable()->item(AVM_REGION_WHOLE, 1)->text()),
                qPrintable(w_->fitting()->metricsTable()->item(AVM_REGION_WHOLE, 4)->text()));
    std::fflush(stdout);
    // Behaviour: the view follows the solver (redrawn repeatedly while it runs), the GUI thread
    // does no pipeline work (the worker builds every frame), and the event loop stays free most
    // of the time. Bars (Testing/Benchmarks/results/viewer.md has the measured distributions):
    // with native VTK windows the longest gap was 71.6-85.0 ms with the other work at nice 10-15
    // and 146-331 ms at load 4-9 with jobs at nice 0 (2 cores, software GL), median gap 10-12 ms;
    // asserted with margin for a loaded CI machine. The 100 ms bar is checked in the
    // results file, not here (a shared CI machine's load decides the wall time).
    QVERIFY2(s.framesDrawn >= 5, qPrintable(QString("only %1 frames drawn during the fit").arg(s.framesDrawn)));
    QVERIFY(s.renders3d >= 5);
    QVERIFY(s.framesPrepared >= s.framesDrawn);
    QVERIFY2(s.maxStallMs < 1000.0, qPrintable(QString("event loop stalled %1 ms").arg(s.maxStallMs)));
    QVERIFY2(pct(0.5) < 50.0, qPrintable(QString("median event-loop gap %1 ms").arg(pct(0.5))));
    const double* x = api_->quadmesh_points(mesh);
    for (size_t i = 0; i < 3 * api_->quadmesh_point_count(mesh); ++i) QVERIFY(std::isfinite(x[i]));
    QCOMPARE(w_->fitting()->metricsTable()->item(AVM_REGION_WHOLE, 4)->text(), QString::number(inverted));
    QVERIFY(w_->fitting()->metricsTable()->item(AVM_REGION_WHOLE, 1)->text().toDouble() < 1.0);  // chamfer mm
    // The final mesh against the fitting issue's quality bars (fit from the curves clicked above):
    // no inverted quad, >= 99% of quads with min angle >= 30 deg, median aspect ratio <= 1.5.
    // (The dense paths the fit receives are kept in <build>/Testing/viewer_gui_annotations/paths.)
    QVERIFY2(inverted == 0, qPrintable(QString("%1 inverted quads (min scaled Jacobian %2)").arg(inverted).arg(minSj)));
    QVERIFY2(angleOkPct >= 99.0, qPrintable(QString("%1% of quads with min angle >= 30 deg (bar 99%)").arg(angleOkPct)));
    QVERIFY2(medianAspect <= 1.5, qPrintable(QString("median aspect ratio %1").arg(medianAspect)));
  }

  void colourAndScreenshots() {
    w_->fitting()->setColorMode("distance");
    frameValve();
    w_->scene()->renderAll();
    QVERIFY(w_->exportPanel()->saveScreenshot(shotsDir() + "/viewer_fit_distance.png"));
    w_->fitting()->setColorMode("scaled_jacobian");
    w_->scene()->renderAll();
    QVERIFY(w_->exportPanel()->saveScreenshot(shotsDir() + "/viewer_fit_scaled_jacobian.png"));
    smallCopy("viewer_fit_scaled_jacobian");
    QCOMPARE(QString::fromStdString(w_->scene()->fitView()->colorTitle()), QString("scaled_jacobian"));
  }

  // The FE export of the fitted mesh (shells, then solids with the default 2 layers) runs in a
  // worker thread: seconds of offset building that must not freeze the window.
  void exportFittedFe() {
    for (const bool solid : {false, true}) {
      const QString path = tmp_.filePath(solid ? "fitted_solid.inp" : "fitted_shell.inp");
      double gap = 0;
      QVERIFY2(exportAndWait(path, solid, &gap), qPrintable(w_->scene()->lastError()));
      const avm::FeExportStats& s = w_->exportPanel()->lastFeExportStats();
      std::printf("EXPORT %s of the fitted mesh: status %d, %.2f s (build %.0f ms, write %.0f ms), longest event-loop "
                  "gap %.1f ms\n", solid ? "solid" : "shell", s.status, s.seconds, s.buildMs, s.writeMs, gap);
      std::fflush(stdout);
      std::string why;
      const bool valid = fitMeetsGuarantees(&why);
      if (solid) std::printf("EXPORT the fit %s its guarantees (%s)\n", valid ? "meets" : "misses", why.c_str());
      if (solid && s.status != AVM_OK) {
        // A fit from hand-clicked curves can leave a few tangled cells (the fit reports them); the
        // solid export then refuses, naming the cell, since it moves no fitted node more than
        // 0.1 mm and thins no hexahedron below 20 %. What must hold: a message with the place, and
        // no file, not even a partial one; on a fit that meets its guarantees the solid is owed.
        QVERIFY2(!valid, qPrintable("the fit meets its guarantees, yet the solid was refused: " + s.message));
        QVERIFY2(s.message.contains("surface cell"), qPrintable(s.message));
        QVERIFY2(!QFileInfo::exists(path), qPrintable(path));
        continue;
      }
      QVERIFY2(s.status == AVM_OK, qPrintable(s.message));
      QVERIFY(QFileInfo(path).size() > 1000);
      // the fit's own bar for the event loop (1 s), and far below the export's duration
      QVERIFY2(gap < std::min(1000.0, 0.8 * (s.buildMs + s.writeMs)), qPrintable(QString("stalled %1 ms").arg(gap)));
    }
  }

  void cancelStopsQuickly() {
    QTest::mouseClick(w_->findChild<QPushButton*>("runFit"), Qt::LeftButton);
    // a screenshot of the live fit in progress (stage 3 or later), then Cancel
    QElapsedTimer mid;
    mid.start();
    while (w_->fitting()->fitRunning() && mid.elapsed() < 30000 && w_->findChild<QProgressBar*>("fitProgress")->value() < 300) QTest::qWait(10);
    QVERIFY(w_->fitting()->fitRunning());
    QVERIFY(w_->exportPanel()->saveScreenshot(shotsDir() + "/viewer_fit_live.png"));
    smallCopy("viewer_fit_live");
    QTest::qWait(100);
    QVERIFY(w_->fitting()->fitRunning());
    QTest::mouseClick(w_->findChild<QPushButton*>("cancelFit"), Qt::LeftButton);
    QVERIFY(waitFit(5000));
    const avm::FitRunStats s = w_->fitting()->lastFitStats();
    std::printf("CANCEL: status %d after %.2f s, cancel latency %.0f ms (the solver's next callback stopped it after "
                "%.0f ms)\n", s.status, s.seconds, s.cancelLatencyMs, s.cancelAckMs);
    QCOMPARE(s.status, static_cast<int>(AVM_ERR_CANCELLED));
    // measured 74-653 ms with the machine at load 12-16 (the solver's iteration and a redraw in
    // progress both have to end); "a fraction of a second", with margin for a loaded CI machine
    QVERIFY2(s.cancelLatencyMs >= 0 && s.cancelLatencyMs < 1000, qPrintable(QString("cancel took %1 ms").arg(s.cancelLatencyMs)));
    const AvmQuadMesh* mesh = w_->scene()->currentMesh();
    QVERIFY(mesh);
    const double* x = api_->quadmesh_points(mesh);
    for (size_t i = 0; i < 3 * api_->quadmesh_point_count(mesh); ++i) QVERIFY(std::isfinite(x[i]));
  }

  void exportMeshAndFe() {
    QVERIFY(w_->exportPanel()->exportMesh(tmp_.filePath("fitted.vtp")));
    double gap = 0;
    QVERIFY2(exportAndWait(tmp_.filePath("valve.inp"), false, &gap), qPrintable(w_->scene()->lastError()));
    QVERIFY2(w_->exportPanel()->lastFeExportStats().status == AVM_OK, qPrintable(w_->exportPanel()->lastFeExportStats().message));
    QVERIFY(QFileInfo(tmp_.filePath("fitted.vtp")).size() > 1000);
    QVERIFY(QFileInfo(tmp_.filePath("valve.inp")).size() > 1000);
  }

  void cleanupTestCase() { delete w_; }
};

// Every top-level event dispatch is timed while gEventStats.on: wall time and the GUI thread's
// CPU time (CLOCK_THREAD_CPUTIME_ID). On a machine shared with other jobs the wall time of an
// event includes waiting for a core; its CPU time is what it costs when the GUI thread has a
// core (with LP_NUM_THREADS=0 Mesa's llvmpipe rasterises in the calling thread, so the CPU time
// includes the drawing). AVM_GUI_PROFILE=1 prints every event over 30 ms.
class ProfiledApp : public QApplication {
 public:
  using QApplication::QApplication;
  bool notify(QObject* o, QEvent* e) override {
    if (depth_ > 0 || (!gEventStats.on && !profile_)) return QApplication::notify(o, e);
    ++depth_;
    const char* cls = o->metaObject()->className();  // before: the receiver may delete itself
    const QString name = o->objectName();
    const int type = static_cast<int>(e->type());
    QElapsedTimer t;
    t.start();
    const double cpu0 = threadCpuMs();
    const bool r = QApplication::notify(o, e);
    const double ms = t.nsecsElapsed() / 1e6, cpu = threadCpuMs() - cpu0;
    --depth_;
    if (gEventStats.on) {
      gEventStats.maxWallMs = std::max(gEventStats.maxWallMs, ms);
      gEventStats.maxCpuMs = std::max(gEventStats.maxCpuMs, cpu);
      ++gEventStats.count;
      gEventStats.over100Wall += ms > 100 ? 1 : 0;
      gEventStats.over100Cpu += cpu > 100 ? 1 : 0;
    }
    if (profile_ && ms > 30)
      std::printf("SLOW EVENT %.1f ms (CPU %.1f ms): type %d to %s '%s'\n", ms, cpu, type, cls, qPrintable(name));
    return r;
  }
  bool profile_ = std::getenv("AVM_GUI_PROFILE") != nullptr;
  int depth_ = 0;
};

int main(int argc, char** argv) {
  // No multisampling: with software OpenGL (Mesa llvmpipe, Xvfb, remote desktops) 8x MSAA
  // multiplies the cost of every redraw, and the live fit redraws many times a second.
  vtkOpenGLRenderWindow::SetGlobalMaximumNumberOfMultiSamples(0);
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
  ProfiledApp app(argc, argv);
  TestViewerGui t;
  return QTest::qExec(&t, argc, argv);
}

#include "test_viewer_gui.moc"
