// Inference and export in the real viewer window, driven by QTest: open a generated case with
// its CT (the localiser places the ROI box by itself), drag the box's centre handle in the 3D
// view, Run inference (UNet-Disp, the shipped model) and check the predicted mesh, then press
// every Export button and check the files. Screenshots go to <build>/Testing/screenshots.
#include "GuiTestUtil.h"

#include "LiveFitView.h"
#include "SliceView.h"

#include <QVTKOpenGLNativeWidget.h>
#include <vtkBoxRepresentation.h>
#include <vtkBoxWidget2.h>
#include <vtkCamera.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkMetaImageWriter.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkOpenGLRenderWindow.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>

#include <QApplication>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QLabel>
#include <QStatusBar>
#include <QImage>
#include <QPushButton>
#include <QCheckBox>
#include <QProgressBar>
#include <QRadioButton>
#include <QSurfaceFormat>
#include <QTableWidget>
#include <QTemporaryDir>
#include <QToolButton>
#include <QtTest>

#include <cmath>
#include <vector>
#include <cstdio>

#include "CollapsibleSection.h"

using namespace avmtest;

class TestViewerInfer : public QObject {
  Q_OBJECT
  QTemporaryDir tmp_;
  avm::PluginLoader loader_;
  const AvmPluginApi* api_ = nullptr;
  avm::MainWindow* w_ = nullptr;
  QString case_;
  double truthCentre_[3] = {0, 0, 0};

  static double dist(const double a[3], const double b[3]) {
    return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
  }
  void expand(const char* section) {
    auto* s = w_->findChild<avm::CollapsibleSection*>(section);
    QVERIFY(s);
    if (!s->isExpanded()) QTest::mouseClick(s->header(), Qt::LeftButton);
    QVERIFY(s->isExpanded());
  }
  // Run the event loop until pred() holds (false after ms); measures the longest gap between
  // 10 ms heartbeat ticks meanwhile.
  template <class Pred>
  bool waitFor(Pred pred, int ms, double* maxGapMs = nullptr) {
    QElapsedTimer t;
    t.start();
    EventLoopProbe probe;
    probe.start();
    while (!pred() && t.elapsed() < ms) QTest::qWait(5);
    if (maxGapMs) *maxGapMs = probe.maxGapMs();
    return pred();
  }

 private slots:
  void initTestCase() {
    api_ = loadModule(&loader_);
    case_ = generateCase(tmp_.filePath("cohort"), 3);
    QVERIFY(!case_.isEmpty());
    // the valve centre the network was trained to find: the bounding-box centre of the valve
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    AvmContext* ctx = api_->context_create();
    for (const char* name : {"wall.vtp", "leaflet0.vtp", "leaflet1.vtp", "leaflet2.vtp"}) {
      AvmSurface* s = nullptr;
      QCOMPARE(api_->surface_read(ctx, QFile::encodeName(QDir(case_).filePath(name)).constData(), &s), AVM_OK);
      const double* x = api_->surface_points(s);
      for (size_t i = 0; i < api_->surface_point_count(s); ++i)
        for (int k = 0; k < 3; ++k) {
          lo[k] = std::min(lo[k], x[3 * i + k]);
          hi[k] = std::max(hi[k], x[3 * i + k]);
        }
      api_->surface_destroy(s);
    }
    api_->context_destroy(ctx);
    for (int k = 0; k < 3; ++k) truthCentre_[k] = 0.5 * (lo[k] + hi[k]);
    w_ = new avm::MainWindow(api_, loader_.path());
    w_->annotation()->setAutosaveDirectory(tmp_.filePath("autosave"));
    w_->exportPanel()->setExportDirectory(tmp_.filePath("export"));
    QDir().mkpath(tmp_.filePath("export"));
    w_->resize(1500, 950);
    w_->show();
    QVERIFY(QTest::qWaitForWindowExposed(w_));
  }

  void roiPlacedByLocaliser() {
    QVERIFY(!w_->inference()->roiPlaced());
    QVERIFY2(w_->inputs()->openCase(case_), qPrintable(w_->scene()->lastError()));
    QVERIFY(w_->inference()->inferenceAvailable());
    double gap = 0;
    QVERIFY2(waitFor([this] { return w_->inference()->roiPlaced() && !w_->inference()->inferenceBusy(); }, 60000, &gap), qPrintable(w_->scene()->lastError()));
    double c[3];
    w_->inference()->roiCentre(c);
    const double err = dist(c, truthCentre_);
    std::printf("ROI: localiser %.0f ms (model load included), centre (%.1f %.1f %.1f), %.1f mm from the valve's box "
                "centre; cube %.1f mm; longest event-loop gap meanwhile %.1f ms\n",
                w_->inference()->lastLocaliseMs(), c[0], c[1], c[2], err, 2 * w_->inference()->roiHalfExtent(), gap);
    std::fflush(stdout);
    QVERIFY2(err < 15.0, qPrintable(QString("ROI centre %1 mm from the valve").arg(err)));
    QVERIFY(std::fabs(2 * w_->inference()->roiHalfExtent() - 1.875 * 31) < 1e-6);  // 32 voxels at 1.875 mm
    QVERIFY(w_->inference()->roiWidget() && w_->inference()->roiWidget()->GetEnabled());
    // the box outline crosses every slice view (they moved to the ROI centre)
    for (int a = 0; a < 3; ++a) QVERIFY2(w_->inference()->roiOutlineLines(a) >= 4, qPrintable(QString("axis %1").arg(a)));
  }

  void dragRoiByHand() {
    QTest::mouseClick(w_->findChild<QRadioButton*>("modeView"), Qt::LeftButton);
    double before[3];
    w_->inference()->roiCentre(before);
    // look at the box obliquely (so that no face handle hides the centre handle), then drag the
    // centre handle 40 pixels to the right
    vtkCamera* cam = w_->renderer3d()->GetActiveCamera();
    cam->SetFocalPoint(before);
    cam->SetPosition(before[0] + 120.0, before[1] - 180.0, before[2] + 90.0);
    cam->SetViewUp(0, 0, 1);
    cam->OrthogonalizeViewUp();
    w_->renderer3d()->ResetCameraClippingRange();
    w_->scene()->renderAll();
    const QPoint at = worldToWidget(w_, {before[0], before[1], before[2]});
    QWindow* view = viewWindow(w_->view3d());
    QTest::mouseMove(view, at);
    QTest::mousePress(view, Qt::LeftButton, Qt::NoModifier, at);
    for (int k = 1; k <= 8; ++k) QTest::mouseMove(view, at + QPoint(5 * k, 0));
    QTest::mouseRelease(view, Qt::LeftButton, Qt::NoModifier, at + QPoint(40, 0));
    QCoreApplication::processEvents();
    double after[3];
    w_->inference()->roiCentre(after);
    const double d[3] = {after[0] - before[0], after[1] - before[1], after[2] - before[2]};
    const double moved = dist(before, after);
    // screen-right in world coordinates: direction of projection x view-up
    double dop[3], up[3], right[3];
    cam->GetDirectionOfProjection(dop);
    cam->GetViewUp(up);
    right[0] = dop[1] * up[2] - dop[2] * up[1];
    right[1] = dop[2] * up[0] - dop[0] * up[2];
    right[2] = dop[0] * up[1] - dop[1] * up[0];
    const double along = d[0] * right[0] + d[1] * right[1] + d[2] * right[2];
    std::printf("ROI: dragged by hand %.1f mm (%.1f mm along screen-right)\n", moved, along);
    std::fflush(stdout);
    QVERIFY2(moved > 3.0 && moved < 60.0, qPrintable(QString("moved %1 mm").arg(moved)));
    QVERIFY(along > 0.9 * moved);
    // the cube keeps the network's size, and the slice outlines follow
    double* b = w_->inference()->roiWidget()->GetRepresentation()->GetBounds();
    QVERIFY(std::fabs((b[1] - b[0]) - 2 * w_->inference()->roiHalfExtent()) < 1e-3);
    // back to the localiser's centre for the prediction
    w_->inference()->setRoiCentre(before);
  }

  void runInference() {
    expand("sectionInference");
    auto* run = w_->findChild<QPushButton*>("runInference");
    QVERIFY(run && run->isEnabled());
    QTest::mouseClick(run, Qt::LeftButton);
    QVERIFY(w_->inference()->inferenceBusy());
    double gap = 0;
    QVERIFY2(waitFor([this] { return !w_->inference()->inferenceBusy(); }, 60000, &gap), "inference did not finish");
    QCOMPARE(w_->scene()->meshSource(), QString("inference"));
    const AvmQuadMesh* mesh = w_->scene()->currentMesh();
    QVERIFY(mesh);
    QCOMPARE(api_->quadmesh_point_count(mesh), static_cast<size_t>(9837));
    const double* x = api_->quadmesh_points(mesh);
    double c[3], lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    w_->inference()->roiCentre(c);
    size_t inside = 0;
    const size_t n = api_->quadmesh_point_count(mesh);
    for (size_t i = 0; i < n; ++i) {
      bool in = true;
      for (int k = 0; k < 3; ++k) {
        QVERIFY(std::isfinite(x[3 * i + k]));
        lo[k] = std::min(lo[k], x[3 * i + k]);
        hi[k] = std::max(hi[k], x[3 * i + k]);
        in = in && std::fabs(x[3 * i + k] - c[k]) <= w_->inference()->roiHalfExtent();
      }
      inside += in ? 1 : 0;
    }
    const double mc[3] = {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])};
    std::printf("INFER: %.0f ms in the worker, %zu nodes, %.1f%% inside the ROI crop, mesh box centre %.1f mm from the "
                "valve's; longest event-loop gap meanwhile %.1f ms\n",
                w_->inference()->lastInferenceMs(), n, 100.0 * inside / n, dist(mc, truthCentre_), gap);
    std::fflush(stdout);
    QVERIFY(inside > n * 9 / 10);              // the mesh comes from the crop
    QVERIFY(dist(mc, truthCentre_) < 15.0);    // and sits on the valve
    QVERIFY(w_->scene()->fitView()->actor()->GetVisibility());
    for (int a = 0; a < 3; ++a) w_->scene()->sliceView(a)->setSliceThrough(c);
    // the screenshot shows the Inference section: fold Annotation and Fitting
    for (const char* sec : {"sectionAnnotation", "sectionFitting"}) {
      auto* s = w_->findChild<avm::CollapsibleSection*>(sec);
      if (s && s->isExpanded()) QTest::mouseClick(s->header(), Qt::LeftButton);
    }
    QTest::qWait(100);  // let the panel lay itself out again
    w_->renderer3d()->ResetCamera();
    w_->scene()->renderAll();
    QVERIFY(w_->exportPanel()->saveScreenshot(shotsDir() + "/viewer_inference.png"));
    QImage(shotsDir() + "/viewer_inference.png").scaledToWidth(750, Qt::SmoothTransformation).save(shotsDir() + "/viewer_inference_small.png");
  }

  // The "Refine onto the CT" check box: the same ROI gives the network's mesh, then the refinement
  // moves it (avm_refine.h) with one progress step per iteration shown in the panel; unchecked again,
  // the next run is the network's mesh again, bit for bit.
  void refineCheckBox() {
    auto* box = w_->findChild<QCheckBox*>("refineInference");
    auto* run = w_->findChild<QPushButton*>("runInference");
    QVERIFY(box && run && !box->isChecked());
    const AvmQuadMesh* plain = w_->scene()->currentMesh();
    QVERIFY(plain);
    const size_t n = api_->quadmesh_point_count(plain);
    std::vector<double> before(api_->quadmesh_points(plain), api_->quadmesh_points(plain) + 3 * n);
    QTest::mouseClick(box, Qt::LeftButton);
    QVERIFY(box->isChecked() && w_->inference()->refineEnabled());
    QTest::mouseClick(run, Qt::LeftButton);
    QVERIFY(w_->inference()->inferenceBusy());
    QVERIFY(!box->isEnabled());  // not changed while a run uses it
    auto* bar = w_->findChild<QProgressBar*>("refineProgress");
    QVERIFY(bar);
    bool barSeen = false;
    QVERIFY2(waitFor([&] { barSeen = barSeen || bar->isVisible(); return !w_->inference()->inferenceBusy(); }, 120000),
             "refined inference did not finish");
    const AvmRefineReport& rep = w_->inference()->lastRefineReport();
    const AvmQuadMesh* refined = w_->scene()->currentMesh();
    QVERIFY(refined && api_->quadmesh_point_count(refined) == n);
    double moved = 0;
    const double* x = api_->quadmesh_points(refined);
    for (size_t i = 0; i < n; ++i) {
      const double d[3] = {x[3 * i] - before[3 * i], x[3 * i + 1] - before[3 * i + 1], x[3 * i + 2] - before[3 * i + 2]};
      moved += std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) / n;
    }
    auto* status = w_->findChild<QLabel*>("inferenceStatus");
    std::printf("REFINE: %d iterations, %d progress steps, nodes moved %.3f mm on average (report %.3f), bar seen %d\n",
                rep.iterations, w_->inference()->lastRefineProgressSteps(), moved, rep.mean_move_mm, barSeen ? 1 : 0);
    std::fflush(stdout);
    QVERIFY(rep.iterations >= 1);
    QCOMPARE(w_->inference()->lastRefineProgressSteps(), static_cast<int>(rep.iterations));
    QVERIFY(barSeen);
    QVERIFY(moved > 0.01 && moved < 3.0);               // it moved the mesh, not away from the valve
    QVERIFY(std::fabs(moved - rep.mean_move_mm) < 1e-6); // the report describes this mesh
    QVERIFY2(status && status->text().contains("refined onto the CT"), qPrintable(status ? status->text() : QString()));
    QVERIFY(box->isEnabled());
    QTest::mouseClick(box, Qt::LeftButton);
    QVERIFY(!box->isChecked());
    QTest::mouseClick(run, Qt::LeftButton);
    QVERIFY2(waitFor([this] { return !w_->inference()->inferenceBusy(); }, 60000), "inference did not finish");
    const double* y = api_->quadmesh_points(w_->scene()->currentMesh());
    for (size_t i = 0; i < 3 * n; ++i) QCOMPARE(y[i], before[i]);
    QCOMPARE(w_->inference()->lastRefineProgressSteps(), 0);
  }

  // Models that say what they know (issue 19 part 3): the note matches what the shipped model's
  // sidecar records (nothing, or this CT within / outside its training data); a copy of it whose sidecar records a
  // training spacing of 0.2-0.3 mm and a field of view of 10-20 mm (this CT is outside both)
  // predicts the same way, and the panel and the status bar show the logic's warnings.
  void domainWarnings() {
    auto* note = w_->findChild<QLabel*>("inferenceDomain");
    QVERIFY(note && !note->isHidden());
    const AvmInferDomain& shipped = w_->inference()->lastDomain();
    const char* expect = !shipped.known ? "records no training data"
                                        : (shipped.n_warnings ? "outside the model's training data" : "within the model's training data");
    std::printf("DOMAIN: shipped model: known %d, %d warnings\n", shipped.known, shipped.n_warnings);
    QVERIFY2(note->text().contains(expect), qPrintable(note->text()));
    const QString models = QString::fromUtf8(AVM_RESOURCES_DIR) + "/Models/";
    const QString dir = tmp_.filePath("model_copy");
    QVERIFY(QDir().mkpath(dir));
    for (const char* f : {"avm_unetdisp.onnx", "avm_unetdisp_nodes.bin", "avm_localiser.onnx"})
      QVERIFY(QFile::copy(models + f, dir + "/" + f));
    QFile in(models + "avm_unetdisp.json");
    QVERIFY(in.open(QIODevice::ReadOnly));
    QJsonObject sidecar = QJsonDocument::fromJson(in.readAll()).object();
    auto range = [](double lo, double hi) {
      return QJsonObject{{"min", QJsonArray{lo, lo, lo}}, {"max", QJsonArray{hi, hi, hi}}};
    };
    QJsonObject pct = range(-1.0, 1.0);
    pct["p"] = QJsonArray{1, 50, 99};
    sidecar["training_data"] = QJsonObject{{"spacing_mm", range(0.2, 0.3)}, {"field_of_view_mm", range(10, 20)},
                                           {"crop_percentiles", pct}};
    QFile out(dir + "/avm_unetdisp.json");
    QVERIFY(out.open(QIODevice::WriteOnly));
    out.write(QJsonDocument(sidecar).toJson());
    out.close();
    QVERIFY(w_->inference()->setModelPath(dir + "/avm_unetdisp.onnx"));
    QVERIFY(w_->inference()->startInference());
    QVERIFY2(waitFor([this] { return !w_->inference()->inferenceBusy(); }, 60000), "inference did not finish");
    QCOMPARE(w_->scene()->meshSource(), QString("inference"));  // warned, not refused
    const AvmInferDomain& d = w_->inference()->lastDomain();
    QCOMPARE(d.known, 1);
    QVERIFY(d.n_warnings >= 2);
    std::printf("DOMAIN: %d warnings, first: %s\n", d.n_warnings, d.warnings[0]);
    QVERIFY2(note->text().contains("outside the model's training data") && note->text().contains("voxel spacing"),
             qPrintable(note->text()));
    QVERIFY(!note->isHidden());
    const QString bar = w_->statusBar()->currentMessage();
    QVERIFY2(bar.startsWith("Inference: ") && bar.contains("warning") && bar.contains(QString::fromUtf8(d.warnings[0])),
             qPrintable(bar));
    QVERIFY(w_->inference()->setModelPath(QString()));  // back to the shipped model
  }

  void exportButtons() {
    expand("sectionExport");
    const QDir out(tmp_.filePath("export"));
    auto click = [this](const char* name) {
      auto* b = w_->findChild<QPushButton*>(name);
      QVERIFY2(b, name);
      QTest::mouseClick(b, Qt::LeftButton);
      // the FE exports run in a worker thread: wait for the file
      QTRY_VERIFY_WITH_TIMEOUT(!w_->exportPanel()->feExportBusy(), 120000);
    };
    // the predicted mesh: .vtp and the shell FE mesh
    click("exportMesh");
    AvmContext* ctx = api_->context_create();
    AvmQuadMesh* back = nullptr;
    QCOMPARE(api_->quadmesh_read(ctx, QFile::encodeName(out.filePath("mesh.vtp")).constData(), &back), AVM_OK);
    QCOMPARE(api_->quadmesh_point_count(back), api_->quadmesh_point_count(w_->scene()->currentMesh()));
    const double* a = api_->quadmesh_points(back);
    const double* b = api_->quadmesh_points(w_->scene()->currentMesh());
    for (size_t i = 0; i < 3 * api_->quadmesh_point_count(back); ++i) QVERIFY(std::fabs(a[i] - b[i]) < 1e-4);
    api_->quadmesh_destroy(back);
    api_->context_destroy(ctx);
    QTest::mouseClick(w_->findChild<QRadioButton*>("feShell"), Qt::LeftButton);
    click("exportInp");
    QFile inp(out.filePath("valve.inp"));
    QVERIFY2(inp.open(QIODevice::ReadOnly), qPrintable(w_->scene()->lastError()));
    const QByteArray inpText = inp.readAll();
    QVERIFY(inpText.contains("TYPE=S4,") && !inpText.contains("C3D8R"));
    // The shipped model's prediction is too rough for a solid mesh (folded quads; the FE
    // module refuses it) and for the measurements: the rest uses a well-formed mesh opened
    // from a file (the template), as a user opens a mesh fitted earlier.
    QVERIFY2(w_->inputs()->openMesh(QString::fromUtf8(AVM_RESOURCES_DIR) + "/Templates/avm_template_default.vtp"),
             qPrintable(w_->scene()->lastError()));
    QCOMPARE(w_->scene()->meshSource(), QString("file"));
    QTest::mouseClick(w_->findChild<QRadioButton*>("feSolid"), Qt::LeftButton);
    click("exportFeb");
    QFile feb(out.filePath("valve.feb"));
    QVERIFY2(feb.open(QIODevice::ReadOnly), qPrintable(w_->scene()->lastError()));
    const QByteArray febText = feb.readAll();
    QVERIFY(febText.contains("<febio_spec") && febText.contains("hex8"));
    click("exportVtu");
    QVERIFY2(QFileInfo(out.filePath("valve.vtu")).size() > 10000, qPrintable(w_->scene()->lastError()));
    click("measure");
    QVERIFY2(w_->exportPanel()->measureTable()->rowCount() > 10, qPrintable(w_->scene()->lastError()));
    const double annulusMin = w_->exportPanel()->measureTable()->item(0, 1)->text().toDouble();
    QVERIFY2(annulusMin > 20.0 && annulusMin < 30.0, qPrintable(w_->exportPanel()->measureTable()->item(0, 1)->text()));  // template: 24.4 mm
    click("exportMeasurements");
    QFile json(out.filePath("measurements.json"));
    QVERIFY2(json.open(QIODevice::ReadOnly), qPrintable(w_->scene()->lastError()));
    QVERIFY(json.readAll().contains("annulus_min_diameter"));
    click("screenshot");
    QImage shot(out.filePath("screenshot.png"));
    QVERIFY(!shot.isNull() && shot.width() >= 1000);
    w_->renderer3d()->ResetCamera();
    w_->scene()->renderAll();
    QTest::qWait(100);
    QVERIFY(w_->exportPanel()->saveScreenshot(shotsDir() + "/viewer_export.png"));
  }

  // A CT wider than the shipped model's training CTs (the case's CT padded with air to 200 mm a
  // side): the panel switches to the any-field-of-view model by itself, says so, and the ROI still
  // lands on the valve; the case's own CT goes back to the shipped model's localiser.
  void wideFieldOfViewSwitchesLocaliser() {
    if (!QFile::exists(QString::fromUtf8(AVM_RESOURCES_DIR) + "/Models/avm_unetdisp_anyfov.onnx"))
      QSKIP("the any-field-of-view model is not installed");
    AvmContext* ctx = api_->context_create();
    AvmVolume* v = nullptr;
    QCOMPARE(api_->volume_read(ctx, QFile::encodeName(QDir(case_).filePath("ct.nii.gz")).constData(), &v), AVM_OK);
    int32_t d[3];
    double sp[3], org[3], dir[9];
    api_->volume_dims(v, d);
    api_->volume_spacing(v, sp);
    api_->volume_origin(v, org);
    api_->volume_direction(v, dir);
    for (int i = 0; i < 9; ++i) QVERIFY(std::fabs(dir[i] - (i % 4 == 0 ? 1.0 : 0.0)) < 1e-9);  // stored in LPS order
    int pad[3], D[3];
    for (int a = 0; a < 3; ++a) {
      pad[a] = static_cast<int>(std::ceil((200.0 - d[a] * sp[a]) / (2 * sp[a])));
      QVERIFY(pad[a] > 0);
      D[a] = d[a] + 2 * pad[a];
    }
    vtkNew<vtkImageData> img;
    img->SetDimensions(D);
    img->SetSpacing(sp);
    img->SetOrigin(org[0] - pad[0] * sp[0], org[1] - pad[1] * sp[1], org[2] - pad[2] * sp[2]);
    vtkNew<vtkFloatArray> hu;
    hu->SetNumberOfValues(static_cast<vtkIdType>(D[0]) * D[1] * D[2]);
    hu->Fill(-1000.0);
    const float* src = api_->volume_voxels_const(v);
    for (int k = 0; k < d[2]; ++k)
      for (int j = 0; j < d[1]; ++j)
        for (int i = 0; i < d[0]; ++i)
          hu->SetValue((static_cast<vtkIdType>(k + pad[2]) * D[1] + (j + pad[1])) * D[0] + (i + pad[0]),
                       src[(static_cast<size_t>(k) * d[1] + j) * d[0] + i]);
    img->GetPointData()->SetScalars(hu);
    api_->volume_destroy(v);
    api_->context_destroy(ctx);
    const QString wide = tmp_.filePath("wide_ct.mha");
    vtkNew<vtkMetaImageWriter> writer;
    writer->SetInputData(img);
    writer->SetFileName(QFile::encodeName(wide).constData());
    writer->SetCompression(false);
    writer->Write();
    QVERIFY(QFileInfo(wide).size() > 0);

    QVERIFY2(w_->inputs()->openCt(wide), qPrintable(w_->scene()->lastError()));
    QVERIFY2(waitFor([this] { return w_->inference()->roiPlaced() && !w_->inference()->inferenceBusy(); }, 90000),
             qPrintable(w_->scene()->lastError()));
    const QString summary = w_->inference()->localiserSummary();
    QVERIFY2(summary.startsWith("coarse + windowed") && summary.contains("avm_unetdisp_anyfov.onnx") &&
                 summary.contains("larger than"), qPrintable(summary));
    auto* status = w_->findChild<QLabel*>("inferenceStatus");
    QVERIFY(status && status->text().contains("coarse + windowed"));
    double c[3];
    w_->inference()->roiCentre(c);
    const double err = dist(c, truthCentre_);
    // The panel's criterion, as on the case's own CT: the valve inside the 58 mm crop. The localiser's
    // accuracy on wide CTs (2 mm, on a synthetic chest) is check_infer_fov's.
    QVERIFY2(err < 15.0, qPrintable(QString("ROI centre %1 mm from the valve on the 200 mm CT").arg(err)));

    QVERIFY2(w_->inputs()->openCt(QDir(case_).filePath("ct.nii.gz")), qPrintable(w_->scene()->lastError()));
    QVERIFY2(waitFor([this] { return w_->inference()->roiPlaced() && !w_->inference()->inferenceBusy(); }, 60000),
             qPrintable(w_->scene()->lastError()));
    QVERIFY2(w_->inference()->localiserSummary().startsWith("whole-CT (the model's)"),
             qPrintable(w_->inference()->localiserSummary()));
  }

  void cleanupTestCase() { delete w_; }
};

int main(int argc, char** argv) {
  vtkOpenGLRenderWindow::SetGlobalMaximumNumberOfMultiSamples(0);
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
  QApplication app(argc, argv);
  TestViewerInfer t;
  return QTest::qExec(&t, argc, argv);
}

#include "test_viewer_infer.moc"
