// Autosave survives a SIGKILL: the viewer runs as a child process (this executable with
// --child), annotates by clicks (every edit autosaved atomically), saves what it holds as the
// expected state, says READY; the parent kills it with SIGKILL, starts a fresh viewer on the
// same case and checks the restored annotations equal the expected ones.
#include "GuiTestUtil.h"

#include "CurveAnnotationWidget.h"
#include "LandmarkPlacementWidget.h"

#include <QVTKOpenGLNativeWidget.h>
#include <vtkOpenGLRenderWindow.h>

#include <QApplication>
#include <QProcess>
#include <QRadioButton>
#include <QSurfaceFormat>
#include <QTemporaryDir>
#include <QtTest>

#include <csignal>
#include <cstdio>
#include <cstring>

using namespace avmtest;

static int runChild(const QString& caseDir, const QString& autosave, const QString& expected) {
  avm::PluginLoader loader;
  const AvmPluginApi* api = loadModule(&loader);
  avm::MainWindow w(api, loader.path());
  w.annotation()->setAutosaveDirectory(autosave);
  w.resize(1400, 900);
  w.show();
  if (!QTest::qWaitForWindowExposed(&w) || !w.inputs()->openCase(caseDir)) return 3;
  // one curve (5 clicks) and three landmarks
  QTest::mouseClick(w.findChild<QRadioButton*>("modeCurves"), Qt::LeftButton);
  clickRow(w.curveWidget()->list(), AVM_FIT_CURVE_FREE_EDGE0 + 1);
  const auto truth = readCurve(api, QDir(caseDir).filePath("leaflet1_free_edge.mrk.json"));
  for (int k = 0; k < 5; ++k) {
    avm::Point3 n;
    const avm::Point3 p = onSurfaceNear(w.surfacePolyData(AVM_COMPONENT_LEAFLET1), truth[(truth.size() - 1) * k / 4], &n);
    clickWorldPoint(&w, p, n, 20.0);
  }
  QTest::mouseClick(w.findChild<QRadioButton*>("modeLandmarks"), Qt::LeftButton);
  const auto lms = readLandmarks(api, QDir(caseDir).filePath("landmarks.mrk.json"));
  for (int i = 0; i < 3; ++i) {
    avm::Point3 n;
    const avm::Point3 p = onSurfaceNear(w.surfacePolyData(AVM_COMPONENT_WALL), lms[i].second, &n);
    const avm::Point3 out = wallOutward(&w, p);
    clickRow(w.landmarkWidget()->list(), i);
    clickWorldPoint(&w, p, {-out[0], -out[1], -out[2]}, 4.0);
  }
  QString err;
  if (!w.model()->save(expected, &err)) return 4;
  std::printf("READY %d %zu %zu\n", w.model()->editCount(), w.model()->curve(AVM_FIT_CURVE_FREE_EDGE0 + 1).nodes.size(),
              w.model()->state().landmarks.size());
  std::fflush(stdout);
  return QApplication::exec();  // until killed
}

class TestViewerAutosave : public QObject {
  Q_OBJECT
 private slots:
  void survivesSigkill() {
    QTemporaryDir tmp;
    const QString caseDir = generateCase(tmp.filePath("cohort"));
    QVERIFY(!caseDir.isEmpty());
    const QString autosave = tmp.filePath("autosave"), expected = tmp.filePath("expected");
    QProcess child;
    child.setProcessChannelMode(QProcess::ForwardedErrorChannel);
    child.start(QCoreApplication::applicationFilePath(), {"--child", caseDir, autosave, expected});
    QVERIFY(child.waitForStarted(10000));
    QByteArray out;
    QElapsedTimer t;
    t.start();
    while (!out.contains("READY") && t.elapsed() < 60000) {
      child.waitForReadyRead(200);
      out += child.readAllStandardOutput();
      if (child.state() == QProcess::NotRunning) break;
    }
    QVERIFY2(out.contains("READY"), out.constData());
    std::printf("child: %s", out.constData());
    ::kill(static_cast<pid_t>(child.processId()), SIGKILL);
    QVERIFY(child.waitForFinished(10000));
    QCOMPARE(child.exitStatus(), QProcess::CrashExit);

    avm::PluginLoader loader;
    const AvmPluginApi* api = loadModule(&loader);
    avm::MainWindow w(api, loader.path());
    w.annotation()->setAutosaveDirectory(autosave);
    w.show();
    QVERIFY(w.inputs()->openCase(caseDir));  // restores the autosave
    avm::AnnotationModel want(api);
    QString err;
    QVERIFY2(want.load(expected, &err), qPrintable(err));
    QVERIFY(!want.state().landmarks.empty());
    QVERIFY(w.model()->state() == want.state());
  }
};

int main(int argc, char** argv) {
  // No multisampling: with software OpenGL (Mesa llvmpipe, Xvfb, remote desktops) 8x MSAA
  // multiplies the cost of every redraw, and the live fit redraws many times a second.
  vtkOpenGLRenderWindow::SetGlobalMaximumNumberOfMultiSamples(0);
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
  QApplication app(argc, argv);
  if (argc == 5 && std::strcmp(argv[1], "--child") == 0) return runChild(argv[2], argv[3], argv[4]);
  TestViewerAutosave t;
  return QTest::qExec(&t, argc, argv);
}

#include "test_viewer_autosave.moc"
