// Open segmentation... in the real viewer window: the label map `avm synth` writes
// (labels.nii.gz) becomes the four target surfaces in a worker thread (progress shown while the
// event loop runs), each within 0.3 mm (mean) of the surface that generated the labels, written
// as wall.vtp / leaflet0..2.vtp, with the extraction's report in the Inputs panel; a file that is
// not a volume, a label the map names but the file lacks, a missing file and a cancelled run
// each leave the current surfaces as they were, and the messages name the file (and the label).
#include "GuiTestUtil.h"

#include <QVTKOpenGLNativeWidget.h>
#include <vtkOpenGLRenderWindow.h>

#include <QAction>
#include <QApplication>
#include <QLabel>
#include <QMenuBar>
#include <QProgressBar>
#include <QPushButton>
#include <QSignalSpy>
#include <QSurfaceFormat>
#include <QTemporaryDir>
#include <QtTest>

#include <algorithm>
#include <cstdio>
#include <vector>

using namespace avmtest;

class TestViewerSegmentation : public QObject {
  Q_OBJECT
  avm::PluginLoader loader_;
  const AvmPluginApi* api_ = nullptr;
  avm::MainWindow* w_ = nullptr;
  QTemporaryDir tmp_;
  QString case_;

  avm::InputsPanel* inputs() const { return w_->inputs(); }

  // Run the event loop until the extraction started by openSegmentation has finished; the
  // progress bar's largest value meanwhile into *maxProgress.
  int waitSegmentation(int* maxProgress = nullptr) {
    QSignalSpy done(inputs(), &avm::InputsPanel::segmentationFinished);
    auto* bar = w_->findChild<QProgressBar*>("segmentationProgress");
    int best = 0;
    QElapsedTimer t;
    t.start();
    while (done.isEmpty() && t.elapsed() < 90000) {
      QTest::qWait(10);
      best = std::max(best, bar->value());
    }
    if (maxProgress) *maxProgress = best;
    return done.isEmpty() ? -100 : done.takeFirst().at(0).toInt();
  }

  // Mean distance from the scene's surface c to the generating surface (case folder file).
  double meanDistanceToGenerating(int c, double* maxOut) {
    const QString name = c == 0 ? "wall" : QString("leaflet%1").arg(c - 1);
    AvmContext* ctx = api_->context_create();
    AvmSurface* truth = nullptr;
    double mean = -1;
    if (api_->surface_read(ctx, QFile::encodeName(QDir(case_).filePath(name + ".vtp")).constData(), &truth) == AVM_OK) {
      const AvmSurface* s = w_->scene()->surface(c);
      const size_t n = api_->surface_point_count(s);
      std::vector<double> d(n);
      if (n > 0 && api_->distances_to_surface(ctx, truth, n, api_->surface_points(s), d.data()) == AVM_OK) {
        double sum = 0, mx = 0;
        for (double x : d) {
          sum += x;
          mx = std::max(mx, x);
        }
        mean = sum / static_cast<double>(n);
        *maxOut = mx;
      }
    }
    api_->surface_destroy(truth);
    api_->context_destroy(ctx);
    return mean;
  }

 private slots:
  void initTestCase() {
    api_ = loadModule(&loader_);
    case_ = generateCase(tmp_.filePath("cohort"), 3);
    QVERIFY(!case_.isEmpty());
    QVERIFY(QFile::exists(QDir(case_).filePath("labels.nii.gz")));
    w_ = new avm::MainWindow(api_, loader_.path());
    w_->annotation()->setAutosaveDirectory(tmp_.filePath("autosave"));
    w_->show();
    QVERIFY(QTest::qWaitForWindowExposed(w_));
  }

  void menuEntry() {
    auto* action = w_->findChild<QAction*>("actionOpenSegmentation");
    QVERIFY(action);
    QCOMPARE(action->text(), QString("Open segmentation..."));
    bool inFileMenu = false;
    for (QAction* menu : w_->menuBar()->actions())
      if (menu->menu() && menu->text().contains("File")) inFileMenu = menu->menu()->actions().contains(action);
    QVERIFY(inFileMenu);
  }

  void labelMapGivesTheFourSurfaces() {
    const QString out = tmp_.filePath("extracted");
    QElapsedTimer t;
    t.start();
    QVERIFY2(inputs()->openSegmentation(QDir(case_).filePath("labels.nii.gz"), QString(), out),
             qPrintable(w_->scene()->lastError()));
    QVERIFY(inputs()->segmentationBusy());
    QVERIFY(w_->scene()->surfacesBusy());
    QVERIFY(!w_->fitting()->startFit());  // the targets are being replaced
    int maxProgress = 0;
    const int st = waitSegmentation(&maxProgress);
    QCOMPARE(st, static_cast<int>(AVM_OK));
    std::printf("SEGMENTATION: %.1f s in the viewer (%.1f s in the library); largest progress %d/1000 seen\n",
                t.elapsed() / 1e3, inputs()->lastSegmentation().report.seconds, maxProgress);
    QVERIFY(maxProgress > 0);  // the worker's progress reached the panel while it ran
    QVERIFY(!w_->scene()->surfacesBusy());
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
      const QString name = c == 0 ? "wall" : QString("leaflet%1").arg(c - 1);
      QCOMPARE(w_->scene()->surfacePath(c), QDir(out).filePath(name + ".vtp"));
      QVERIFY(QFile::exists(w_->scene()->surfacePath(c)));
      QVERIFY(w_->scene()->surfacePolyData(c)->GetNumberOfCells() > 100);
      double mx = 0;
      const double mean = meanDistanceToGenerating(c, &mx);
      std::printf("SEGMENTATION: %s: %lld triangles, extracted -> generating mean %.3f mm, max %.3f mm\n",
                  qPrintable(name), static_cast<long long>(w_->scene()->surfacePolyData(c)->GetNumberOfCells()), mean, mx);
      QVERIFY(mean >= 0);
      QVERIFY2(mean < 0.3, qPrintable(QString("%1: mean %2 mm").arg(name).arg(mean)));
      QVERIFY2(mx < 1.5, qPrintable(QString("%1: max %2 mm").arg(name).arg(mx)));
    }
    // the report: one line per structure, with what was repaired, and the sources
    const QString report = w_->findChild<QLabel*>("segmentationReport")->text();
    QVERIFY(report.contains("islands removed"));
    QVERIFY(report.contains("surface holes filled"));
    QVERIFY(report.contains("label 1"));
    QVERIFY(report.contains("leaflet2 (label 4)"));
    QVERIFY(report.contains("wall cut at the rim curves beside the file"));
    QCOMPARE(w_->scene()->caseDir(), QFileInfo(out).absoluteFilePath());
    QVERIFY(w_->scene()->templateMesh());  // ready to annotate and fit
  }

  // A file that is not a volume, a label the file lacks, a missing file, a bad map, Cancel: the
  // surfaces stay those of the last good extraction.
  void failuresChangeNothing() {
    vtkPolyData* before = w_->scene()->surfacePolyData(AVM_COMPONENT_WALL);
    const QString beforePath = w_->scene()->surfacePath(AVM_COMPONENT_WALL);
    const QString bad = tmp_.filePath("not_a_volume.nii.gz");
    {
      QFile f(bad);
      QVERIFY(f.open(QIODevice::WriteOnly));
      f.write("this is not a NIfTI file, nor gzip");
    }
    QVERIFY(inputs()->openSegmentation(bad, QString(), tmp_.filePath("bad_out")));
    int st = waitSegmentation();
    QVERIFY(st != static_cast<int>(AVM_OK) && st != -100);
    QVERIFY2(w_->scene()->lastError().contains(bad), qPrintable(w_->scene()->lastError()));
    QVERIFY(w_->findChild<QLabel*>("segmentationReport")->text().contains(bad));
    QVERIFY(!QFile::exists(tmp_.filePath("bad_out/wall.vtp")));
    QCOMPARE(w_->scene()->surfacePolyData(AVM_COMPONENT_WALL), before);

    // a label the map asks for and the file does not have: named, with the structure
    const QString labels = QDir(case_).filePath("labels.nii.gz");
    QVERIFY(inputs()->openSegmentation(labels, "leaflet2=9", tmp_.filePath("label9")));
    st = waitSegmentation();
    QVERIFY(st != static_cast<int>(AVM_OK) && st != -100);
    const QString why = w_->scene()->lastError();
    std::printf("SEGMENTATION: missing label: %s\n", qPrintable(why));
    QVERIFY2(why.contains(labels) && why.contains("label 9") && why.contains("leaflet2"), qPrintable(why));
    QVERIFY(!QFile::exists(tmp_.filePath("label9/wall.vtp")));
    QCOMPARE(w_->scene()->surfacePolyData(AVM_COMPONENT_WALL), before);

    // refused before any work: a missing file, a map that is not structure=value
    QVERIFY(!inputs()->openSegmentation(tmp_.filePath("missing.nii.gz")));
    QVERIFY(w_->scene()->lastError().contains(tmp_.filePath("missing.nii.gz")));
    QVERIFY(!inputs()->openSegmentation(labels, "wall"));
    QVERIFY2(w_->scene()->lastError().contains(labels) && w_->scene()->lastError().contains("structure=value"),
             qPrintable(w_->scene()->lastError()));
    QVERIFY(!inputs()->segmentationBusy());

    // Cancel while it runs: cancelled, nothing written, nothing replaced
    QVERIFY(inputs()->openSegmentation(labels, QString(), tmp_.filePath("cancelled")));
    QTest::qWait(50);
    QTest::mouseClick(w_->findChild<QPushButton*>("cancelSegmentation"), Qt::LeftButton);
    st = waitSegmentation();
    QCOMPARE(st, static_cast<int>(AVM_ERR_CANCELLED));
    QVERIFY(!QFile::exists(tmp_.filePath("cancelled/wall.vtp")));
    QCOMPARE(w_->scene()->surfacePolyData(AVM_COMPONENT_WALL), before);
    QCOMPARE(w_->scene()->surfacePath(AVM_COMPONENT_WALL), beforePath);
  }

  void cleanupTestCase() { delete w_; }
};

int main(int argc, char** argv) {
  vtkOpenGLRenderWindow::SetGlobalMaximumNumberOfMultiSamples(0);
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
  QApplication app(argc, argv);
  TestViewerSegmentation t;
  return QTest::qExec(&t, argc, argv);
}

#include "test_viewer_segmentation.moc"
