// MainWindow: the Fitting and Export sections (live fit in a worker thread, colouring,
// per-region metrics, mesh / FE / screenshot export).
#include "MainWindow.h"

#include "AvmVtkConvert.h"
#include "CurveAnnotationWidget.h"
#include "LiveFitView.h"
#include "SliceView.h"

#include <QVTKOpenGLNativeWidget.h>
#include <vtkPNGWriter.h>
#include <vtkPolyData.h>
#include <vtkRenderWindow.h>
#include <vtkWindowToImageFilter.h>

#include <QComboBox>
#include <QElapsedTimer>
#include <QFile>
#include <QFileInfo>
#include <QHeaderView>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>
#include <QStatusBar>
#include <QTableWidget>
#include <QVBoxLayout>

#include <algorithm>
#include <cmath>

namespace avm {

QWidget* MainWindow::buildFittingSection() {
  auto* w = new QWidget;
  auto* layout = new QVBoxLayout(w);
  runFit_ = new QPushButton("Run fit (Algorithm 1)");
  runFit_->setObjectName("runFit");
  cancelFit_ = new QPushButton("Cancel");
  cancelFit_->setObjectName("cancelFit");
  cancelFit_->setEnabled(false);
  auto* row = new QHBoxLayout;
  row->addWidget(runFit_);
  row->addWidget(cancelFit_);
  layout->addLayout(row);
  progress_ = new QProgressBar;
  progress_->setObjectName("fitProgress");
  progress_->setRange(0, 1000);
  progress_->setFormat("idle");
  progress_->setTextVisible(true);
  layout->addWidget(progress_);
  fitStatus_ = new QLabel("");
  fitStatus_->setWordWrap(true);
  layout->addWidget(fitStatus_);
  auto* colorRow = new QHBoxLayout;
  colorRow->addWidget(new QLabel("Colour by"));
  colorMode_ = new QComboBox;
  colorMode_->setObjectName("colorMode");
  colorMode_->addItem("component");
  colorMode_->addItem("distance");
  for (int m = 0; m < AVM_QUAD_METRIC_COUNT; ++m)
    colorMode_->addItem(QString::fromUtf8(api_->quad_metric_name(static_cast<AvmQuadMetric>(m))));
  colorRow->addWidget(colorMode_, 1);
  layout->addLayout(colorRow);
  connect(colorMode_, &QComboBox::currentTextChanged, this, [this](const QString&) {
    applyColorMode();
    renderAll();
  });
  table_ = new QTableWidget(AVM_REGION_COUNT, 6);
  table_->setObjectName("metricsTable");
  table_->setHorizontalHeaderLabels({"region", "chamfer", "Hausdorff", "mesh->target", "inverted", "min SJ"});
  table_->verticalHeader()->hide();
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  table_->setMinimumHeight(170);
  layout->addWidget(table_);
  connect(runFit_, &QPushButton::clicked, this, [this] { startFit(); });
  connect(cancelFit_, &QPushButton::clicked, this, &MainWindow::cancelFit);
  return w;
}

AvmFitTargets* MainWindow::buildTargets() {
  AvmFitTargets* t = api_->fit_targets_create(ctx_);
  if (!t) return nullptr;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    if (api_->surface_read(ctx_, QFile::encodeName(surfacePaths_[static_cast<size_t>(c)]).constData(), &t->surfaces[c]) !=
        AVM_OK) {
      fail(QString::fromUtf8(api_->context_message(ctx_)));
      api_->fit_targets_destroy(t);
      return nullptr;
    }
  }
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
    const CurveAnnotation& c = model_->curve(i);
    std::vector<double> xyz;
    for (const Point3& p : c.path) xyz.insert(xyz.end(), p.begin(), p.end());
    const bool closed = AnnotationModel::curveClosed(i);
    t->curves[i] = api_->polyline_create(ctx_, api_->fit_curve_name(i), c.path.size(), xyz.data(), closed);
    if (!t->curves[i]) {
      fail(QString("curve %1: %2").arg(api_->fit_curve_name(i), api_->context_message(ctx_)));
      api_->fit_targets_destroy(t);
      return nullptr;
    }
  }
  if (!model_->state().landmarks.empty()) {
    t->landmarks = api_->landmarks_create(ctx_);
    for (const auto& kv : model_->state().landmarks) api_->landmarks_set(ctx_, t->landmarks, kv.first.c_str(), kv.second.data());
  }
  std::snprintf(t->source, sizeof t->source, "%s (annotations in the viewer)", caseDir_.toUtf8().constData());
  return t;
}

bool MainWindow::startFit() {
  if (thread_) return false;
  if (!template_ || !surfaces_[0]) {
    fail("open a case (surfaces and template) before fitting");
    return false;
  }
  if (!model_->allDone()) {
    fail("every boundary curve must be drawn before fitting (see the Annotation list)");
    return false;
  }
  AvmFitTargets* targets = buildTargets();
  if (!targets) return false;
  AvmQuadMesh* templ = api_->quadmesh_clone(ctx_, template_);
  if (!templ) {
    api_->fit_targets_destroy(targets);
    fail(QString::fromUtf8(api_->context_message(ctx_)));
    return false;
  }
  fit_->setMesh(quadMeshToPolyData(*api_, template_));
  for (int a = 0; a < 3; ++a) {
    slices_[static_cast<size_t>(a)]->setCutInput(cutIds_[AVM_COMPONENT_COUNT][static_cast<size_t>(a)], fit_->mesh());
    slices_[static_cast<size_t>(a)]->setCutVisible(cutIds_[AVM_COMPONENT_COUNT][static_cast<size_t>(a)], true);
  }
  colorMode_->blockSignals(true);
  colorMode_->setCurrentText("component");
  colorMode_->blockSignals(false);
  stats_ = FitRunStats();
  showSurfaceLod(true);
  worker_ = new FitWorker(api_, templ, targets);
  thread_ = new QThread(this);
  worker_->moveToThread(thread_);
  connect(thread_, &QThread::started, worker_, &FitWorker::run);
  connect(worker_, &FitWorker::frameReady, this, &MainWindow::onFrameReady, Qt::QueuedConnection);
  connect(worker_, &FitWorker::finished, this, &MainWindow::onFitFinished, Qt::QueuedConnection);
  runFit_->setEnabled(false);
  cancelFit_->setEnabled(true);
  progress_->setValue(0);
  progress_->setFormat("starting");
  beatClock_.start();
  lastBeat_ = 0;
  heartbeat_.start();
  fitClock_.start();
  thread_->start();
  return true;
}

void MainWindow::cancelFit() {
  if (!worker_) return;
  cancelClock_.start();
  worker_->requestCancel();
  progress_->setFormat("cancelling...");
}

void MainWindow::onFrameReady() {
  if (!worker_ || frameStep_ >= 0) return;  // a frame is being drawn: its end looks for the next
  frameStep_ = 0;
  QTimer::singleShot(0, this, &MainWindow::frameStep);
}

void MainWindow::frameStep() {
  if (frameStep_ < 0) return;  // a step left over from a finished fit
  if (!worker_) {
    frameStep_ = -1;
    return;
  }
  QElapsedTimer clock;
  clock.start();
  if (frameStep_ == 0) {
    if (!worker_->takeFrame(&frame_)) {
      frameStep_ = -1;
      return;
    }
    frameMs_ = 0;
    if (!frame_.points.empty()) fit_->updatePoints(frame_.points.data(), frame_.points.size() / 3);
    progress_->setValue(static_cast<int>(std::lround(1000.0 * frame_.fraction)));
    progress_->setFormat(QString("stage %1 %2, iteration %3, cost %4")
                             .arg(frame_.stage)
                             .arg(frame_.stageName)
                             .arg(frame_.iteration)
                             .arg(frame_.cost, 0, 'g', 4));
    view3d_->renderWindow()->Render();
  } else {
    slices_[static_cast<size_t>(frameStep_ - 1)]->render();
  }
  const double ms = clock.nsecsElapsed() / 1e6;
  stats_.maxFrameMs = std::max(stats_.maxFrameMs, ms);
  frameMs_ += ms;
  if (++frameStep_ <= 3) {
    QTimer::singleShot(0, this, &MainWindow::frameStep);
    return;
  }
  stats_.meanFrameMs = (stats_.meanFrameMs * stats_.framesDrawn + frameMs_) / (stats_.framesDrawn + 1);
  ++stats_.framesDrawn;
  // the next frame, if the solver made one meanwhile (after a short breath for input events)
  frameStep_ = 0;
  QTimer::singleShot(5, this, &MainWindow::frameStep);
}

void MainWindow::onFitFinished(int status, const QString& message) {
  // The solver has stopped: the GUI has control back (the result is drawn below).
  if (cancelClock_.isValid() && status == AVM_ERR_CANCELLED) stats_.cancelLatencyMs = cancelClock_.nsecsElapsed() / 1e6;
  heartbeat_.stop();
  stats_.seconds = fitClock_.nsecsElapsed() / 1e9;
  frameStep_ = -1;
  showSurfaceLod(false);
  cancelClock_.invalidate();
  stats_.status = status;
  stats_.message = message;
  stats_.callbacks = worker_->callbackCount();
  if (status == AVM_ERR_CANCELLED) stats_.cancelAckMs = worker_->cancelAckMs();
  AvmQuadMesh* result = worker_->takeResult();
  thread_->quit();
  thread_->wait();
  delete worker_;
  worker_ = nullptr;
  thread_->deleteLater();
  thread_ = nullptr;
  runFit_->setEnabled(true);
  cancelFit_->setEnabled(false);
  if (result) {
    api_->quadmesh_destroy(fitted_);
    fitted_ = result;
    fit_->updatePoints(api_->quadmesh_points(fitted_), api_->quadmesh_point_count(fitted_));
    updateMetrics();
  }
  const QString what = status == AVM_OK ? "fit done" : (status == AVM_ERR_CANCELLED ? "fit cancelled" : "fit failed");
  progress_->setFormat(what);
  if (status == AVM_OK) progress_->setValue(1000);
  fitStatus_->setText(QString("%1 in %2 s: %3 progress callbacks, %4 frames drawn (longest %9 ms, mean %10 ms), "
                              "%5 3D renders, longest event-loop gap %6 ms%7%8")
                          .arg(what)
                          .arg(stats_.seconds, 0, 'f', 2)
                          .arg(stats_.callbacks)
                          .arg(stats_.framesDrawn)
                          .arg(stats_.renders3d)
                          .arg(stats_.maxStallMs, 0, 'f', 1)
                          .arg(stats_.cancelLatencyMs >= 0 ? QString(", cancel took %1 ms (solver stopped after %2 ms)")
                                                                 .arg(stats_.cancelLatencyMs, 0, 'f', 0)
                                                                 .arg(stats_.cancelAckMs, 0, 'f', 0)
                                                           : QString())
                          .arg(message.isEmpty() || status == AVM_ERR_CANCELLED ? QString() : "\n" + message)
                          .arg(stats_.maxFrameMs, 0, 'f', 1)
                          .arg(stats_.meanFrameMs, 0, 'f', 1));
  std::fprintf(stderr, "avm-viewer: %s\n", fitStatus_->text().toLocal8Bit().constData());
  if (status != AVM_OK && status != AVM_ERR_CANCELLED) fail(message);
  renderAll();
  emit fitFinished(status);
}

void MainWindow::updateMetrics() {
  if (!fitted_) return;
  AvmEvaluation ev;
  AvmEvalOptions opt;
  opt.distance_mode = AVM_DISTANCE_POINT_TO_SURFACE;
  opt.compute_quality = 1;
  const AvmSurface* surfs[AVM_COMPONENT_COUNT] = {surfaces_[0], surfaces_[1], surfaces_[2], surfaces_[3]};
  AvmLandmarks* lm = nullptr;
  if (!model_->state().landmarks.empty()) {
    lm = api_->landmarks_create(ctx_);
    for (const auto& kv : model_->state().landmarks) api_->landmarks_set(ctx_, lm, kv.first.c_str(), kv.second.data());
  }
  const AvmStatus st = api_->evaluate_surfaces(ctx_, fitted_, surfs, lm, &opt, &ev);
  api_->landmarks_destroy(lm);
  if (st != AVM_OK) {
    fail(QString::fromUtf8(api_->context_message(ctx_)));
    return;
  }
  for (int r = 0; r < AVM_REGION_COUNT; ++r) {
    const AvmRegionEval& e = ev.region[r];
    const QStringList cells = {QString::fromUtf8(api_->eval_region_name(r)),
                               e.available ? QString::number(e.chamfer, 'f', 3) : "-",
                               e.available ? QString::number(e.hausdorff, 'f', 3) : "-",
                               e.available ? QString::number(e.pred_to_ref_mean, 'f', 3) : "-",
                               e.has_quality ? QString::number(e.inverted_cells) : "-",
                               e.has_quality ? QString::number(e.quality[AVM_QUAD_SCALED_JACOBIAN].stats.min, 'f', 3) : "-"};
    for (int c = 0; c < cells.size(); ++c) table_->setItem(r, c, new QTableWidgetItem(cells[c]));
  }
}

void MainWindow::setColorMode(const QString& mode) { colorMode_->setCurrentText(mode); }

void MainWindow::applyColorMode() {
  const AvmQuadMesh* mesh = fitted_;
  const QString mode = colorMode_->currentText();
  if (!mesh || mode == "component") {
    fit_->colorByComponent();
    return;
  }
  const size_t n = api_->quadmesh_point_count(mesh);
  const size_t nq = api_->quadmesh_quad_count(mesh);
  if (mode == "distance") {
    std::vector<int> comp(n, -1);
    const int32_t* quads = api_->quadmesh_quads(mesh);
    const int32_t* cc = api_->quadmesh_components(mesh);
    for (size_t q = 0; q < nq; ++q)
      for (int k = 0; k < 4; ++k) comp[static_cast<size_t>(quads[4 * q + k])] = cc ? cc[q] : 0;
    std::vector<double> dist(n, 0.0);
    const double* xyz = api_->quadmesh_points(mesh);
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
      std::vector<double> pts;
      std::vector<size_t> ids;
      for (size_t i = 0; i < n; ++i)
        if (comp[i] == c) {
          pts.insert(pts.end(), xyz + 3 * i, xyz + 3 * i + 3);
          ids.push_back(i);
        }
      std::vector<double> d(ids.size());
      if (!ids.empty() && api_->distances_to_surface(ctx_, surfaces_[static_cast<size_t>(c)], ids.size(), pts.data(),
                                                     d.data()) == AVM_OK)
        for (size_t k = 0; k < ids.size(); ++k) dist[ids[k]] = d[k];
    }
    fit_->colorByScalars("distance to target (mm)", dist, true, 0.0, 0.5);
    return;
  }
  for (int m = 0; m < AVM_QUAD_METRIC_COUNT; ++m) {
    if (mode != api_->quad_metric_name(static_cast<AvmQuadMetric>(m))) continue;
    std::vector<double> v(nq);
    if (api_->quad_quality(ctx_, mesh, static_cast<AvmQuadMetric>(m), v.data()) != AVM_OK) {
      fail(QString::fromUtf8(api_->context_message(ctx_)));
      return;
    }
    double lo = 1e300, hi = -1e300;
    for (double x : v) {
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
    double alo, ahi;
    if (api_->quad_metric_acceptable_range(static_cast<AvmQuadMetric>(m), &alo, &ahi)) {
      lo = std::max(lo, alo);
      hi = std::min(hi, ahi);
      if (hi <= lo) hi = lo + 1e-6;
    }
    fit_->colorByScalars(mode.toStdString(), v, false, lo, hi);
  }
}

bool MainWindow::exportMesh(const QString& path) {
  if (!fitted_) {
    fail("no fitted mesh to save yet");
    return false;
  }
  if (api_->quadmesh_write(ctx_, fitted_, QFile::encodeName(path).constData()) != AVM_OK) {
    fail(QString::fromUtf8(api_->context_message(ctx_)));
    return false;
  }
  statusBar()->showMessage("Saved " + path);
  return true;
}

bool MainWindow::exportFe(const QString& path, bool solid) {
  if (!fitted_) {
    fail("no fitted mesh to export yet");
    return false;
  }
  AvmFeOptions opt;
  api_->fe_options_default(&opt);
  opt.solid = solid ? 1 : 0;
  AvmFeMesh* fe = nullptr;
  AvmStatus st = api_->fe_mesh_build(ctx_, fitted_, &opt, &fe);
  const QString ext = QFileInfo(path).suffix().toLower();
  const QByteArray p = QFile::encodeName(path);
  if (st == AVM_OK) {
    if (ext == "inp")
      st = api_->fe_write_inp(ctx_, fe, &opt, p.constData());
    else if (ext == "feb")
      st = api_->fe_write_feb(ctx_, fe, &opt, p.constData());
    else if (ext == "vtu")
      st = api_->fe_write_vtu(ctx_, fe, p.constData());
    else {
      api_->fe_mesh_destroy(fe);
      fail(path + ": FE export writes .inp, .feb or .vtu");
      return false;
    }
  }
  api_->fe_mesh_destroy(fe);
  if (st != AVM_OK) {
    fail(QString::fromUtf8(api_->context_message(ctx_)));
    return false;
  }
  statusBar()->showMessage("Exported " + path);
  return true;
}

bool MainWindow::saveScreenshot(const QString& path) {
  const bool ok = grab().save(path, "PNG");
  if (!ok) fail(path + ": cannot write the screenshot");
  return ok;
}

}  // namespace avm
