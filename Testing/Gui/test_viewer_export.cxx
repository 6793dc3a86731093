// The Export section's FE export in the real viewer window, driven by QTest: the layer and
// thickness controls (the API's defaults and ranges), a solid and a shell export run in the
// worker thread while the event loop keeps running (buttons disabled meanwhile), the written
// .inp checked against the controls (elements = layers x quads, nodes = (layers + 1) x surface
// nodes, column heights = thickness, layers equally spaced, section thickness of shells), and
// exports to a missing directory / onto a directory / into a read-only directory that fail with
// a dialog naming the file and leave no file (nor temporary file) behind. The mesh is the default
// template, opened from a file as a user opens a mesh fitted earlier.
#include "GuiTestUtil.h"

#include "CollapsibleSection.h"
#include "LiveFitView.h"

#include <QVTKOpenGLNativeWidget.h>
#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkOpenGLRenderWindow.h>

#include <QApplication>
#include <QCheckBox>
#include <QDoubleSpinBox>
#include <QLabel>
#include <QMessageBox>
#include <QProgressBar>
#include <QPushButton>
#include <QRadioButton>
#include <QSettings>
#include <QSpinBox>
#include <QStatusBar>
#include <QSurfaceFormat>
#include <QTableWidget>
#include <QTemporaryDir>
#include <QtTest>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <vector>

using namespace avmtest;

// The parts of an Abaqus .inp the checks need.
struct InpFile {
  std::vector<std::array<double, 3>> nodes;  // *NODE, in id order (ids checked to run 1..n)
  std::map<QString, int> elementsByType;     // *ELEMENT TYPE= -> count
  std::map<QString, double> shellThickness;  // *SHELL SECTION ELSET= -> thickness line
  int solidSections = 0;
};

static bool readInp(const QString& path, InpFile* out, QString* why) {
  QFile f(path);
  if (!f.open(QIODevice::ReadOnly | QIODevice::Text)) {
    *why = path + ": cannot open";
    return false;
  }
  enum { None, Node, Element, ShellSection } block = None;
  QString key;
  while (!f.atEnd()) {
    const QString line = QString::fromUtf8(f.readLine()).trimmed();
    if (line.startsWith("**")) continue;
    if (line.startsWith('*')) {
      block = None;
      const QStringList parts = line.split(',', Qt::SkipEmptyParts);
      const QString kw = parts.value(0).trimmed().toUpper();
      auto param = [&](const QString& name) {
        for (const QString& p : parts)
          if (p.trimmed().toUpper().startsWith(name + "=")) return p.trimmed().mid(name.size() + 1);
        return QString();
      };
      if (kw == "*NODE") block = Node;
      if (kw == "*ELEMENT") {
        block = Element;
        key = param("TYPE");
      }
      if (kw == "*SHELL SECTION") {
        block = ShellSection;
        key = param("ELSET");
      }
      if (kw == "*SOLID SECTION") ++out->solidSections;
      continue;
    }
    if (line.isEmpty()) continue;
    const QStringList v = line.split(',');
    if (block == Node) {
      if (v.size() != 4 || v[0].toInt() != static_cast<int>(out->nodes.size()) + 1) {
        *why = "bad *NODE line: " + line;
        return false;
      }
      out->nodes.push_back({{v[1].toDouble(), v[2].toDouble(), v[3].toDouble()}});
    } else if (block == Element) {
      ++out->elementsByType[key];
    } else if (block == ShellSection) {
      out->shellThickness[key] = v[0].toDouble();
      block = None;
    }
  }
  return true;
}

static double dist(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

class TestViewerExport : public QObject {
  Q_OBJECT
  QTemporaryDir tmp_;
  avm::PluginLoader loader_;
  const AvmPluginApi* api_ = nullptr;
  avm::MainWindow* w_ = nullptr;
  QString out_;

  template <class T>
  T* find(const char* name) {
    T* c = w_->findChild<T*>(name);
    if (!c) qFatal("no widget %s", name);
    return c;
  }
  // Type a value into a spin box the way a user does (select, type, Return).
  void typeInto(QAbstractSpinBox* box, const QString& text) {
    box->setFocus();
    box->selectAll();
    QTest::keyClicks(box, text);
    QTest::keyClick(box, Qt::Key_Return);
  }
  // Click an export button and run the event loop until the export has finished; meanwhile a
  // 10 ms timer measures the longest gap between its ticks (a GUI-thread export would stall it
  // for the whole export) and counts the ticks while the export was running.
  struct Run {
    bool started = false, finished = false, buttonsDisabledWhileBusy = false, busyBar = false;
    double maxGapMs = 0;
    int ticksWhileBusy = 0;
    double seconds = 0;
  };
  Run clickAndWait(const char* button, int timeoutMs = 120000) {
    Run r;
    QElapsedTimer total;
    avmtest::EventLoopProbe probe([&] {
      if (w_->exportPanel()->feExportBusy()) ++r.ticksWhileBusy;
    });
    QSignalSpy done(w_, &avm::MainWindow::feExportFinished);
    total.start();
    probe.start();
    QTest::mouseClick(find<QPushButton>(button), Qt::LeftButton);
    r.started = w_->exportPanel()->feExportBusy();
    if (r.started) {
      r.buttonsDisabledWhileBusy = true;
      for (const char* b : {"exportInp", "exportFeb", "exportVtu"}) r.buttonsDisabledWhileBusy &= !find<QPushButton>(b)->isEnabled();
      r.buttonsDisabledWhileBusy &= !find<QDoubleSpinBox>("feWallThickness")->isEnabled();
      auto* bar = find<QProgressBar>("feExportProgress");
      r.busyBar = bar->minimum() == 0 && bar->maximum() == 0;
    }
    while (w_->exportPanel()->feExportBusy() && total.elapsed() < timeoutMs) QTest::qWait(5);
    probe.stop();
    r.maxGapMs = probe.maxGapMs();
    r.seconds = total.nsecsElapsed() / 1e9;
    r.finished = !w_->exportPanel()->feExportBusy() && done.count() == 1;
    return r;
  }
  static QStringList leftovers(const QString& dir) {
    return QDir(dir).entryList({"*.avm-tmp-*", ".avm-tmp-*"}, QDir::Files | QDir::Hidden);
  }

 private slots:
  void initTestCase() {
    api_ = loadModule(&loader_);
    out_ = tmp_.filePath("export");
    QVERIFY(QDir().mkpath(out_));
    w_ = new avm::MainWindow(api_, loader_.path());
    w_->annotation()->setAutosaveDirectory(tmp_.filePath("autosave"));
    w_->exportPanel()->setExportDirectory(out_);
    w_->resize(1500, 950);
    w_->show();
    QVERIFY(QTest::qWaitForWindowExposed(w_));
    auto* s = find<avm::CollapsibleSection>("sectionExport");
    if (!s->isExpanded()) QTest::mouseClick(s->header(), Qt::LeftButton);
    QVERIFY(s->isExpanded());
    QVERIFY2(w_->inputs()->openMesh(QString::fromUtf8(AVM_RESOURCES_DIR) + "/Templates/avm_template_default.vtp"),
             qPrintable(w_->scene()->lastError()));
  }

  // The controls start at the API's defaults, with its ranges, say their unit, and the layer
  // count is only editable for solids.
  void controlsDefaults() {
    AvmFeOptions def;
    api_->fe_options_default(&def);
    auto* wall = find<QDoubleSpinBox>("feWallThickness");
    auto* leaflet = find<QDoubleSpinBox>("feLeafletThickness");
    auto* layers = find<QSpinBox>("feLayers");
    QCOMPARE(wall->value(), def.thickness[AVM_COMPONENT_WALL]);
    QCOMPARE(leaflet->value(), def.thickness[AVM_COMPONENT_LEAFLET0]);
    QCOMPARE(layers->value(), def.layers);
    // avm_fe.h: thickness 0.01..20 mm, layers 1..16 (avm_fe_options_validate)
    for (QDoubleSpinBox* b : {wall, leaflet}) {
      QCOMPARE(b->minimum(), 0.01);
      QCOMPARE(b->maximum(), 20.0);
      QVERIFY(b->toolTip().contains("mm") && b->suffix().contains("mm"));
    }
    QCOMPARE(layers->minimum(), 1);
    QCOMPARE(layers->maximum(), 16);
    QVERIFY(layers->toolTip().contains("mm"));
    // the options the export takes are the controls' (defaults so far)
    const AvmFeOptions now = w_->exportPanel()->feOptions();
    QCOMPARE(now.layers, def.layers);
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) QCOMPARE(now.thickness[c], def.thickness[c]);
    QVERIFY(find<QRadioButton>("feShell")->isChecked());
    QVERIFY(!layers->isEnabled());
    QTest::mouseClick(find<QRadioButton>("feSolid"), Qt::LeftButton);
    QVERIFY(layers->isEnabled());
    QTest::mouseClick(find<QRadioButton>("feShell"), Qt::LeftButton);
    QVERIFY(!layers->isEnabled());
    // out-of-range input is clamped to the API's range, not passed on
    typeInto(wall, "25");
    QVERIFY(wall->value() <= 20.0);
    wall->setValue(def.thickness[AVM_COMPONENT_WALL]);
  }

  // Solid, 12 layers (an export long enough to see a stall), wall 1.2 mm, leaflets 0.5 mm, set by typing into the controls; the .inp
  // honours them and the GUI kept running while the worker built and wrote it.
  void solidExportHonoursControls() {
    const int L = 12;
    const double tWall = 1.2, tLeaflet = 0.5;
    QTest::mouseClick(find<QRadioButton>("feSolid"), Qt::LeftButton);
    auto* wall = find<QDoubleSpinBox>("feWallThickness");
    auto* leaflet = find<QDoubleSpinBox>("feLeafletThickness");
    typeInto(find<QSpinBox>("feLayers"), QString::number(L));
    typeInto(wall, wall->locale().toString(tWall, 'f', 2));
    typeInto(leaflet, leaflet->locale().toString(tLeaflet, 'f', 2));
    QCOMPARE(find<QSpinBox>("feLayers")->value(), L);
    QCOMPARE(wall->value(), tWall);
    QCOMPARE(leaflet->value(), tLeaflet);

    const Run r = clickAndWait("exportInp");
    const avm::FeExportStats& s = w_->exportPanel()->lastFeExportStats();
    std::printf("EXPORT solid (%d layers) of the template: %.2f s (build %.0f ms, write %.0f ms); longest event-loop gap "
                "%.1f ms, %d heartbeat ticks while it ran\n",
                L, r.seconds, s.buildMs, s.writeMs, r.maxGapMs, r.ticksWhileBusy);
    std::fflush(stdout);
    QVERIFY(r.started);
    QVERIFY2(r.finished, "the export did not finish");
    QCOMPARE(s.status, static_cast<int>(AVM_OK));
    QVERIFY(r.buttonsDisabledWhileBusy);
    QVERIFY(r.busyBar);
    for (const char* b : {"exportInp", "exportFeb", "exportVtu"}) QVERIFY(find<QPushButton>(b)->isEnabled());
    QVERIFY(find<QSpinBox>("feLayers")->isEnabled());
    QVERIFY(find<QLabel>("feExportStatus")->text().contains("Exported valve.inp"));
    // the event loop ran during the export: a GUI-thread export stalls the 10 ms timer for the
    // whole export (tried: 0 ticks, one 406 ms gap for a 367 ms export); 0.8 x leaves room for
    // a loaded machine's scheduling gaps (33-67 ms measured at load 3.5-4.7)
    const double exportMs = s.buildMs + s.writeMs;
    QVERIFY2(r.ticksWhileBusy >= 5, qPrintable(QString("%1 ticks in %2 ms").arg(r.ticksWhileBusy).arg(exportMs)));
    QVERIFY2(r.maxGapMs < std::min(1000.0, 0.8 * exportMs),
             qPrintable(QString("event loop stalled %1 ms during a %2 ms export").arg(r.maxGapMs).arg(exportMs)));

    InpFile inp;
    QString why;
    QVERIFY2(readInp(QDir(out_).filePath("valve.inp"), &inp, &why), qPrintable(why));
    const AvmQuadMesh* m = w_->scene()->currentMesh();
    const size_t nv = api_->quadmesh_point_count(m), nq = api_->quadmesh_quad_count(m);
    QCOMPARE(inp.elementsByType.size(), size_t(1));
    QCOMPARE(inp.elementsByType.begin()->first, QString("C3D8R"));
    QCOMPARE(static_cast<size_t>(inp.elementsByType.begin()->second), static_cast<size_t>(L) * nq);
    QCOMPARE(inp.nodes.size(), static_cast<size_t>(L + 1) * nv);
    QCOMPARE(inp.solidSections, AVM_COMPONENT_COUNT);
    QVERIFY(inp.shellThickness.empty());
    // node (l, v) = l * nv + v: the column of surface node v has height = its component's
    // thickness (the offset may only thin a column where it would fold) and equal layers
    std::vector<int> comp(nv, -1);
    const int32_t* q = api_->quadmesh_quads(m);
    const int32_t* qc = api_->quadmesh_components(m);
    for (size_t c = 0; c < nq; ++c)
      for (int k = 0; k < 4; ++k) comp[static_cast<size_t>(q[4 * c + k])] = qc[c];
    std::array<size_t, AVM_COMPONENT_COUNT> nodes{}, nominal{};
    double worstLayer = 0, tallest = 0;
    for (size_t v = 0; v < nv; ++v) {
      QVERIFY(comp[v] >= 0);
      const double t = comp[v] == AVM_COMPONENT_WALL ? tWall : tLeaflet;
      const double h = dist(inp.nodes[v], inp.nodes[static_cast<size_t>(L) * nv + v]);
      tallest = std::max(tallest, h / t);
      QVERIFY2(h > 1e-3 * t - 1e-9 && h < t + 1e-6, qPrintable(QString("node %1: column %2 mm, thickness %3").arg(v).arg(h).arg(t)));
      ++nodes[static_cast<size_t>(comp[v])];
      if (std::fabs(h - t) < 1e-6) ++nominal[static_cast<size_t>(comp[v])];
      for (int l = 1; l <= L; ++l)
        worstLayer = std::max(worstLayer, std::fabs(dist(inp.nodes[static_cast<size_t>(l - 1) * nv + v], inp.nodes[static_cast<size_t>(l) * nv + v]) - h / L));
    }
    std::printf("EXPORT solid: column height / thickness max %.6f; nominal columns wall %zu/%zu, leaflets %zu/%zu; "
                "largest layer deviation %.2g mm\n",
                tallest, nominal[0], nodes[0], nominal[1] + nominal[2] + nominal[3], nodes[1] + nodes[2] + nodes[3], worstLayer);
    std::fflush(stdout);
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
      QVERIFY2(nominal[static_cast<size_t>(c)] >= nodes[static_cast<size_t>(c)] * 95 / 100,
               qPrintable(QString("component %1: %2 of %3 columns at the set thickness").arg(c).arg(nominal[static_cast<size_t>(c)]).arg(nodes[static_cast<size_t>(c)])));
    QVERIFY(worstLayer < 1e-6);
    QVERIFY2(leftovers(out_).isEmpty(), qPrintable(leftovers(out_).join(", ")));
  }

  // Shells take the thickness controls too (the section thickness of each component), and
  // the other writers run through the same worker.
  void shellExportHonoursThickness() {
    QTest::mouseClick(find<QRadioButton>("feShell"), Qt::LeftButton);
    typeInto(find<QDoubleSpinBox>("feWallThickness"), find<QDoubleSpinBox>("feWallThickness")->locale().toString(2.5, 'f', 2));
    typeInto(find<QDoubleSpinBox>("feLeafletThickness"), find<QDoubleSpinBox>("feLeafletThickness")->locale().toString(0.3, 'f', 2));
    const Run r = clickAndWait("exportInp");
    std::printf("EXPORT shell of the template: %.2f s; longest event-loop gap %.1f ms\n", r.seconds, r.maxGapMs);
    std::fflush(stdout);
    QVERIFY(r.started && r.finished);
    QCOMPARE(w_->exportPanel()->lastFeExportStats().status, static_cast<int>(AVM_OK));
    InpFile inp;
    QString why;
    QVERIFY2(readInp(QDir(out_).filePath("valve.inp"), &inp, &why), qPrintable(why));
    QCOMPARE(inp.elementsByType["S4"], static_cast<int>(api_->quadmesh_quad_count(w_->scene()->currentMesh())));
    QCOMPARE(inp.shellThickness.size(), size_t(AVM_COMPONENT_COUNT));
    QCOMPARE(inp.shellThickness["WALL"], 2.5);
    for (const char* e : {"LEAFLET0", "LEAFLET1", "LEAFLET2"}) QCOMPARE(inp.shellThickness[e], 0.3);
    for (const char* b : {"exportFeb", "exportVtu"}) {
      const Run rr = clickAndWait(b);
      QVERIFY(rr.started && rr.finished);
      QCOMPARE(w_->exportPanel()->lastFeExportStats().status, static_cast<int>(AVM_OK));
    }
    QFile feb(QDir(out_).filePath("valve.feb"));
    QVERIFY(feb.open(QIODevice::ReadOnly));
    const QByteArray febText = feb.readAll();
    QVERIFY(febText.contains("quad4"));
    QCOMPARE(febText.count("<shell_thickness>2.5</shell_thickness>"), 1);  // the wall's ShellDomain
    QCOMPARE(febText.count("<shell_thickness>0.3</shell_thickness>"), 3);  // one per leaflet
    QVERIFY(QFileInfo(QDir(out_).filePath("valve.vtu")).size() > 10000);
    QVERIFY(leftovers(out_).isEmpty());
  }

  // Unwritable targets: the export fails after the build, with a dialog and a status message
  // naming the file and the fault; no file and no temporary file are left; the window goes on.
  void badPathGivesError() {
    struct Bad {
      QString dir, why;
    };
    std::vector<Bad> bad;
    bad.push_back({tmp_.filePath("no/such/folder"), "a missing directory"});
    // valve.inp is itself a directory: the temporary file is written, the rename fails
    const QString onDir = tmp_.filePath("ondir");
    QVERIFY(QDir().mkpath(onDir + "/valve.inp"));
    bad.push_back({onDir, "the target is a directory"});
    const QString readOnly = tmp_.filePath("readonly");
    QVERIFY(QDir().mkpath(readOnly));
    QVERIFY(QFile::setPermissions(readOnly, QFileDevice::ReadOwner | QFileDevice::ExeOwner));
    if (access(QFile::encodeName(readOnly).constData(), W_OK) != 0)  // root may write anyway
      bad.push_back({readOnly, "a read-only directory"});
    else
      std::printf("EXPORT: running as root, the read-only directory case is skipped\n");
    for (const Bad& b : bad) {
      w_->exportPanel()->setExportDirectory(b.dir);
      const QString target = QDir(b.dir).filePath("valve.inp");
      const Run r = clickAndWait("exportInp");
      QVERIFY2(r.started && r.finished, qPrintable(b.why));
      const avm::FeExportStats& s = w_->exportPanel()->lastFeExportStats();
      std::printf("EXPORT to %s: status %d, message: %s\n", qPrintable(b.why), s.status, qPrintable(s.message));
      std::fflush(stdout);
      QVERIFY2(s.status != AVM_OK, qPrintable(b.why));
      QVERIFY2(s.message.contains(target) && s.message.contains("failed"), qPrintable(s.message));
      QCOMPARE(w_->scene()->lastError(), s.message);
      auto* box = w_->findChild<QMessageBox*>("feExportError");
      QVERIFY2(box && box->isVisible(), qPrintable(b.why));
      QVERIFY(box->text().contains(target));
      QVERIFY(find<QLabel>("feExportStatus")->text().contains("failed"));
      for (const char* name : {"exportInp", "exportFeb", "exportVtu"}) QVERIFY(find<QPushButton>(name)->isEnabled());
      QVERIFY(!QFileInfo(target).isFile());
      if (QDir(b.dir).exists()) QVERIFY2(leftovers(b.dir).isEmpty(), qPrintable(leftovers(b.dir).join(", ")));
      box->close();
      QTRY_VERIFY(!w_->findChild<QMessageBox*>("feExportError"));  // deleted on close
    }
    QFile::setPermissions(readOnly, QFileDevice::ReadOwner | QFileDevice::WriteOwner | QFileDevice::ExeOwner);
    // still working: a good export after the failures
    w_->exportPanel()->setExportDirectory(out_);
    QFile::remove(QDir(out_).filePath("valve.inp"));
    const Run r = clickAndWait("exportInp");
    QVERIFY(r.started && r.finished);
    QCOMPARE(w_->exportPanel()->lastFeExportStats().status, static_cast<int>(AVM_OK));
    QVERIFY(QFileInfo(QDir(out_).filePath("valve.inp")).size() > 1000);
  }

  // One export at a time; the mesh may change while an export runs (the worker has a copy).
  void oneExportAtATime() {
    QTest::mouseClick(find<QRadioButton>("feSolid"), Qt::LeftButton);
    QVERIFY(w_->exportPanel()->exportFe(QDir(out_).filePath("first.inp"), true));
    QVERIFY(w_->exportPanel()->feExportBusy());
    QVERIFY(!w_->exportPanel()->exportFe(QDir(out_).filePath("second.inp"), true));
    QVERIFY(w_->scene()->lastError().contains("already running"));
    // replace the current mesh while the worker runs
    QVERIFY2(w_->inputs()->openMesh(QString::fromUtf8(AVM_RESOURCES_DIR) + "/Templates/avm_template_default.vtp"),
             qPrintable(w_->scene()->lastError()));
    QTRY_VERIFY_WITH_TIMEOUT(!w_->exportPanel()->feExportBusy(), 120000);
    QCOMPARE(w_->exportPanel()->lastFeExportStats().status, static_cast<int>(AVM_OK));
    QVERIFY(QFileInfo(QDir(out_).filePath("first.inp")).size() > 1000);
    QVERIFY(!QFileInfo::exists(QDir(out_).filePath("second.inp")));
    QVERIFY(!w_->exportPanel()->exportFe(QDir(out_).filePath("valve.stl"), true));
    QVERIFY(w_->scene()->lastError().contains(".inp, .feb or .vtu"));
    QVERIFY(!w_->exportPanel()->feExportBusy());
  }

  // Closing the window while an export runs waits for it (no crash, no partial file).
  // The choices are remembered: a new window (the next session) starts with them; a value that is
  // not a number keeps the default, one out of range is clamped. The settings are the test's own
  // (GuiTestUtil isolates them in a temporary folder), never the user's.
  void settingsRemembered() {
    QVERIFY(!settingsFolder().startsWith(QDir::homePath() + "/.config"));
    typeInto(find<QDoubleSpinBox>("feWallThickness"), "1.7");
    typeInto(find<QDoubleSpinBox>("feLeafletThickness"), "0.6");
    QTest::mouseClick(find<QRadioButton>("feSolid"), Qt::LeftButton);
    typeInto(find<QSpinBox>("feLayers"), "5");
    {
      avm::MainWindow next(api_, loader_.path());
      auto* wall = next.findChild<QDoubleSpinBox*>("feWallThickness");
      auto* leaflet = next.findChild<QDoubleSpinBox*>("feLeafletThickness");
      auto* layers = next.findChild<QSpinBox*>("feLayers");
      auto* solid = next.findChild<QRadioButton*>("feSolid");
      QVERIFY(wall && leaflet && layers && solid);
      QCOMPARE(wall->value(), 1.7);
      QCOMPARE(leaflet->value(), 0.6);
      QCOMPARE(layers->value(), 5);
      QVERIFY(solid->isChecked());
      QVERIFY(layers->isEnabled());
      QCOMPARE(next.exportPanel()->feOptions().layers, 5);
    }
    {
      QSettings settings("AorticValveMesher", "avm-viewer");
      settings.setValue("export/wall_thickness_mm", "thick");
      settings.setValue("export/solid_layers", 99);
    }
    avm::MainWindow damaged(api_, loader_.path());
    AvmFeOptions def;
    api_->fe_options_default(&def);
    QCOMPARE(damaged.findChild<QDoubleSpinBox*>("feWallThickness")->value(), def.thickness[AVM_COMPONENT_WALL]);
    QCOMPARE(damaged.findChild<QSpinBox*>("feLayers")->value(), 16);
    QCOMPARE(damaged.findChild<QDoubleSpinBox*>("feLeafletThickness")->value(), 0.6);
  }

  // A measure the mesh cannot give shows why instead of a number (issue 21): the template with
  // its leaflets pushed out towards the wall is an open valve, whose coaptation height is not
  // measurable; the other measures are still shown as numbers.
  void measureReasonsShown() {
    AvmContext* ctx = api_->context_create();
    AvmQuadMesh* m = nullptr;
    QCOMPARE(api_->quadmesh_read(ctx, QFile::encodeName(QString::fromUtf8(AVM_RESOURCES_DIR) +
                                                        "/Templates/avm_template_default.vtp").constData(), &m),
             AVM_OK);
    const size_t n = api_->quadmesh_point_count(m), nq = api_->quadmesh_quad_count(m);
    std::vector<double> xyz(api_->quadmesh_points(m), api_->quadmesh_points(m) + 3 * n);
    std::vector<int> leaflet(n, 0);
    const int32_t* quads = api_->quadmesh_quads(m);
    const int32_t* comp = api_->quadmesh_components(m);
    for (size_t q = 0; q < nq; ++q)
      for (int k = 0; k < 4; ++k)
        if (comp[q] != AVM_COMPONENT_WALL) leaflet[static_cast<size_t>(quads[4 * q + k])] = 1;
    for (size_t q = 0; q < nq; ++q)  // nodes shared with the wall (the attachment) stay
      for (int k = 0; k < 4; ++k)
        if (comp[q] == AVM_COMPONENT_WALL) leaflet[static_cast<size_t>(quads[4 * q + k])] = 0;
    double cx = 0, cy = 0, cnt = 0;
    for (size_t i = 0; i < n; ++i)
      if (leaflet[i]) {
        cx += xyz[3 * i];
        cy += xyz[3 * i + 1];
        ++cnt;
      }
    cx /= cnt;
    cy /= cnt;
    for (size_t i = 0; i < n; ++i)  // the template's axis is z: open the leaflets radially
      if (leaflet[i]) {
        const double dx = xyz[3 * i] - cx, dy = xyz[3 * i + 1] - cy, r = std::hypot(dx, dy);
        const double to = std::max(r, 9.0 + 0.2 * r);
        if (r > 1e-9) {
          xyz[3 * i] = cx + dx * to / r;
          xyz[3 * i + 1] = cy + dy * to / r;
        }
      }
    QCOMPARE(api_->quadmesh_set_points(ctx, m, xyz.data()), AVM_OK);
    AvmValveMeasures direct;
    QCOMPARE(api_->measure_valve(ctx, m, 0.0, &direct), AVM_OK);
    std::printf("MEASURE: opened template: opening %.2f mm, closed %d, coaptation: '%s'\n", direct.orifice_opening,
                direct.closed, direct.not_measurable[AVM_MEASURE_COAPTATION]);
    QVERIFY(!direct.closed);
    QVERIFY(direct.not_measurable[AVM_MEASURE_COAPTATION][0] != 0);
    w_->scene()->setCurrentMesh(m, "file");  // the scene owns it now
    api_->context_destroy(ctx);
    QTableWidget* t = w_->exportPanel()->measureTable();
    int coaptation = -1, geometric = -1, valve = -1;
    for (int r = 0; r < t->rowCount(); ++r) {
      const QString name = t->item(r, 0) ? t->item(r, 0)->text() : QString();
      if (name.startsWith("coaptation height")) coaptation = r;
      if (name.startsWith("geometric height")) geometric = r;
      if (name.startsWith("valve")) valve = r;
    }
    QVERIFY(coaptation >= 0 && geometric >= 0 && valve >= 0);
    const QString why = t->item(coaptation, 1)->text();
    QVERIFY2(why.startsWith("not measurable here, because ") &&
                 why.contains(QString::fromUtf8(direct.not_measurable[AVM_MEASURE_COAPTATION])),
             qPrintable(why));
    QVERIFY(!t->item(coaptation, 2));  // no number beside the reason
    QCOMPARE(t->item(valve, 1)->text(), QString("open"));
    bool ok = false;
    const double g = t->item(geometric, 1)->text().toDouble(&ok);
    QVERIFY(ok && g > 5.0);  // the other measures are still numbers
    QVERIFY(w_->statusBar()->currentMessage().contains("not measurable here: coaptation"));
  }

  // The current mesh's check against the fit's FE-surface guarantees is shown (issue 17: never
  // silently), and its failing quads can be highlighted: the template with one wall quad turned
  // inside out (two corners swapped) is reported as not valid, with that quad marked.
  void fitQualityShown() {
    AvmContext* ctx = api_->context_create();
    AvmQuadMesh* m = nullptr;
    QCOMPARE(api_->quadmesh_read(ctx, QFile::encodeName(QString::fromUtf8(AVM_RESOURCES_DIR) +
                                                        "/Templates/avm_template_default.vtp").constData(), &m),
             AVM_OK);
    const int32_t* quads = api_->quadmesh_quads(m);
    const int32_t* comp = api_->quadmesh_components(m);
    size_t bad = 0;
    while (comp[bad] != AVM_COMPONENT_WALL) ++bad;
    bad += 200;  // a quad inside the wall's grid
    QCOMPARE(comp[bad], static_cast<int32_t>(AVM_COMPONENT_WALL));
    std::vector<double> xyz(api_->quadmesh_points(m), api_->quadmesh_points(m) + 3 * api_->quadmesh_point_count(m));
    const int32_t a = quads[4 * bad], b = quads[4 * bad + 2];  // swap opposite corners' positions: the quad folds
    for (int k = 0; k < 3; ++k) std::swap(xyz[3 * static_cast<size_t>(a) + k], xyz[3 * static_cast<size_t>(b) + k]);
    QCOMPARE(api_->quadmesh_set_points(ctx, m, xyz.data()), AVM_OK);
    api_->context_destroy(ctx);
    w_->scene()->setCurrentMesh(m, "file");
    avm::FittingPanel* fit = w_->fitting();
    QVERIFY(fit->haveQuality());
    const AvmFitQuality& q = fit->lastQuality();
    std::printf("QUALITY: %zu inverted, %zu folded, angles %.4f, meets %d\n", q.inverted, q.folded, q.angle_share, q.meets);
    QVERIFY(!q.meets);
    QVERIFY(q.inverted + q.folded >= 1);
    const QString text = w_->findChild<QLabel*>("fitQuality")->text();
    QVERIFY2(text.contains("NOT a valid FE surface"), qPrintable(text));
    auto* box = w_->findChild<QCheckBox*>("highlightFailing");
    QVERIFY(box && box->isEnabled());
    box->click();  // (the panel may be scrolled: a synthetic click on its position could miss)
    QVERIFY(box->isChecked());
    QVERIFY(QString::fromStdString(w_->scene()->fitView()->colorTitle()).startsWith("failing quads"));
    vtkDataArray* marks = w_->scene()->fitView()->mesh()->GetCellData()->GetArray("failing quads (2: worst listed)");
    QVERIFY(marks);
    QVERIFY(marks->GetTuple1(static_cast<vtkIdType>(bad)) >= 1.0);
    int marked = 0;
    for (vtkIdType k = 0; k < marks->GetNumberOfTuples(); ++k) marked += marks->GetTuple1(k) > 0 ? 1 : 0;
    QVERIFY(marked >= 1 && marked < 50);  // the fold and its neighbours, not the whole mesh
    box->click();  // (the panel may be scrolled: a synthetic click on its position could miss)
    QCOMPARE(QString::fromStdString(w_->scene()->fitView()->colorTitle()), QString("component"));

    // the untouched template meets the guarantees and says so
    QVERIFY(w_->inputs()->openMesh(QString::fromUtf8(AVM_RESOURCES_DIR) + "/Templates/avm_template_default.vtp"));
    std::printf("QUALITY: template: meets %d: %s\n", fit->lastQuality().meets, qPrintable(fit->qualityText()));
  }

  void closeDuringExport() {
    QVERIFY(w_->exportPanel()->exportFe(QDir(out_).filePath("closing.inp"), true));
    QVERIFY(w_->exportPanel()->feExportBusy());
    delete w_;
    w_ = nullptr;
    QVERIFY(QFileInfo(QDir(out_).filePath("closing.inp")).size() > 1000);
    QVERIFY(leftovers(out_).isEmpty());
  }

  void cleanupTestCase() { delete w_; }
};

int main(int argc, char** argv) {
  vtkOpenGLRenderWindow::SetGlobalMaximumNumberOfMultiSamples(0);
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
  QApplication app(argc, argv);
  TestViewerExport t;
  return QTest::qExec(&t, argc, argv);
}

#include "test_viewer_export.moc"
