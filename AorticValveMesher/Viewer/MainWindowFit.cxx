// MainWindow: the Fitting section (live fit in a worker thread, colouring, per-region
// metrics) and the mesh / screenshot export (the FE export is in MainWindowExport.cxx).
#include "MainWindow.h"

#include "AvmVtkConvert.h"
#include "CurveAnnotationWidget.h"
#include "LiveFitView.h"
#include "SliceView.h"

#include <vtkPNGWriter.h>
#include <vtkImageData.h>
#include <vtkPolyData.h>
#include <vtkRenderWindow.h>
#include <vtkWindowToImageFilter.h>

#include <QComboBox>
#include <QElapsedTimer>
#include <QFile>
#include <QHeaderView>
#include <QLabel>
#include <QPainter>
#include <QPixmap>
#include <QProgressBar>
#include <QPushButton>
#include <QStatusBar>
#include <QTableWidget>
#include <QVBoxLayout>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <ctime>
#include <functional>

namespace avm {

// CPU time of the calling thread (ms): with LP_NUM_THREADS=0 Mesa's llvmpipe rasterises in the
// GUI thread, so this is what a redraw costs when the thread has a core to itself.
static double threadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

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

std::array<CutPlane, 3> MainWindow::slicePlanes() const {
  std::array<CutPlane, 3> planes;
  for (size_t a = 0; a < 3; ++a) slices_[a]->plane(planes[a].origin.data(), planes[a].normal.data());
  return planes;
}

bool MainWindow::startFit() {
  if (thread_ || finishing_) return false;
  // The event-loop probe starts with the click: everything below counts as GUI time.
  stats_ = FitRunStats();
  beatClock_.start();
  lastBeat_ = 0;
  fitClock_.start();
  if (!template_ || !surfaces_[0]) {
    fail("open a case (surfaces and template) before fitting");
    return false;
  }
  if (!model_->allDone()) {
    fail("every boundary curve must be drawn before fitting (see the Annotation list)");
    return false;
  }
  // A snapshot of what the worker needs; it reads the surfaces and builds the targets itself.
  FitInput input;
  for (size_t c = 0; c < AVM_COMPONENT_COUNT; ++c) input.surfacePaths[c] = QFile::encodeName(surfacePaths_[c]).toStdString();
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
    const CurveAnnotation& c = model_->curve(i);
    for (const Point3& p : c.path) input.curves[static_cast<size_t>(i)].insert(input.curves[static_cast<size_t>(i)].end(), p.begin(), p.end());
    input.closed[static_cast<size_t>(i)] = AnnotationModel::curveClosed(i);
  }
  for (const auto& kv : model_->state().landmarks) input.landmarks[kv.first] = kv.second;
  input.source = caseDir_.toStdString() + " (annotations in the viewer)";
  AvmQuadMesh* templ = api_->quadmesh_clone(ctx_, template_);
  if (!templ) {
    fail(QString::fromUtf8(api_->context_message(ctx_)));
    return false;
  }
  fit_->setMesh(quadMeshToPolyData(*api_, template_));
  fit_->setEdgesVisible(false);  // the live mesh: faces only (edges are a second pass per redraw)
  for (size_t a = 0; a < 3; ++a) {
    slices_[a]->setCutInput(cutIds_[AVM_COMPONENT_COUNT][a], fit_->mesh());
    slices_[a]->setCutVisible(cutIds_[AVM_COMPONENT_COUNT][a], true);
  }
  colorMode_->blockSignals(true);
  colorMode_->setCurrentText("component");
  colorMode_->blockSignals(false);
  showSurfaceLod(true);
  worker_ = new FitWorker(api_, templ, fit_->mesh(), std::move(input), slicePlanes());
  thread_ = new QThread(this);
  worker_->moveToThread(thread_);
  connect(thread_, &QThread::started, worker_, &FitWorker::run);
  connect(worker_, &FitWorker::frameReady, this, &MainWindow::onFrameReady, Qt::QueuedConnection);
  connect(worker_, &FitWorker::finished, this, &MainWindow::onFitFinished, Qt::QueuedConnection);
  for (SliceView* s : slices_)
    connect(s, &SliceView::planeChanged, worker_, [this] {
      if (worker_) worker_->setPlanes(slicePlanes());
    }, Qt::DirectConnection);
  runFit_->setEnabled(false);
  cancelFit_->setEnabled(true);
  progress_->setValue(0);
  progress_->setFormat("starting");
  heartbeat_.start();
  thread_->start();
  stats_.startMs = fitClock_.nsecsElapsed() / 1e6;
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

void MainWindow::applyFrameCuts(const FitFrame& f) {
  const std::array<CutPlane, 3> now = slicePlanes();
  for (size_t a = 0; a < 3; ++a) {
    const int id = cutIds_[AVM_COMPONENT_COUNT][a];
    slices_[a]->setCutInput(id, fit_->mesh());
    // the worker's lines when they were cut on the plane shown now, else the view cuts itself
    slices_[a]->setCutLines(id, f.cuts[a] && f.planes[a] == now[a] ? f.cuts[a].GetPointer() : nullptr);
  }
}

// One live-fit frame in two event-loop turns: step 0 takes the newest prepared frame (points and
// slice lines built by the worker) and redraws the 3D view, step 1 the three slice views. No
// pipeline work is left for the GUI thread but the OpenGL upload and drawing, and Qt composes
// the window between the two steps, so no single event holds the loop for a whole frame.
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
    fit_->swapPoints(frame_.points);
    progress_->setValue(static_cast<int>(std::lround(1000.0 * frame_.fraction)));
    progress_->setFormat(QString("stage %1 %2, iteration %3, cost %4")
                             .arg(frame_.stage)
                             .arg(frame_.stageName)
                             .arg(frame_.iteration)
                             .arg(frame_.cost, 0, 'g', 4));
    view3d_->renderWindow()->Render();
  } else {
    applyFrameCuts(frame_);
    for (SliceView* s : slices_) s->render();
  }
  const double ms = clock.nsecsElapsed() / 1e6;
  stats_.maxFrameMs = std::max(stats_.maxFrameMs, ms);
  frameMs_ += ms;
  if (++frameStep_ <= 1) {
    // after a short breath, so that Qt composes the 3D view and input is handled in between
    QTimer::singleShot(1, this, &MainWindow::frameStep);
    return;
  }
  stats_.meanFrameMs = (stats_.meanFrameMs * stats_.framesDrawn + frameMs_) / (stats_.framesDrawn + 1);
  ++stats_.framesDrawn;
  // The next frame, if the worker made one meanwhile: no sooner than 30 ms, which leaves the
  // loop free for input and the solver the CPU between frames.
  frameStep_ = 0;
  QTimer::singleShot(30, this, &MainWindow::frameStep);
}

void MainWindow::onFitFinished(int status, const QString& message) {
  // The solver has stopped: the GUI has control back. The result and its metrics are ready
  // (computed in the worker); drawing them is spread over the next event-loop turns.
  QElapsedTimer clock;
  clock.start();
  if (cancelClock_.isValid() && status == AVM_ERR_CANCELLED) stats_.cancelLatencyMs = cancelClock_.nsecsElapsed() / 1e6;
  stats_.seconds = fitClock_.nsecsElapsed() / 1e9;
  frameStep_ = -1;
  cancelClock_.invalidate();
  stats_.status = status;
  stats_.message = message;
  stats_.callbacks = worker_->callbackCount();
  stats_.framesPrepared = worker_->framesPrepared();
  stats_.maxPrepareMs = worker_->maxPrepareMs();
  if (status == AVM_ERR_CANCELLED) stats_.cancelAckMs = worker_->cancelAckMs();
  AvmQuadMesh* result = worker_->takeResult();
  FitFrame last;
  const bool haveLast = status == AVM_OK && worker_->takeFrame(&last);
  AvmEvaluation ev;
  const bool haveEval = worker_->evaluation(&ev);
  // the result's measurements, taken in the worker (shared: the lambdas below are copied)
  auto measures = std::make_shared<AvmValveMeasures>();
  auto measureWhy = std::make_shared<QString>();
  AvmStatus measureStatus = AVM_OK;
  const bool haveMeasures = result && worker_->measures(&measureStatus, measures.get(), measureWhy.get());
  thread_->quit();
  thread_->wait();
  delete worker_;
  worker_ = nullptr;
  thread_->deleteLater();
  thread_ = nullptr;
  finishing_ = true;
  runFit_->setEnabled(true);
  cancelFit_->setEnabled(false);
  if (result) {
    api_->quadmesh_destroy(fitted_);
    fitted_ = result;
    fit_->updatePoints(api_->quadmesh_points(fitted_), api_->quadmesh_point_count(fitted_));
    meshSource_ = "fit";
    if (haveEval) fillMetrics(ev);
    else
      for (int r = 0; r < AVM_REGION_COUNT; ++r)
        for (int c = 1; c < table_->columnCount(); ++c) table_->setItem(r, c, new QTableWidgetItem("-"));
  }
  fit_->setEdgesVisible(true);
  for (size_t a = 0; a < 3; ++a) slices_[a]->setCutInput(cutIds_[AVM_COMPONENT_COUNT][a], fit_->mesh());
  if (haveLast) {
    applyFrameCuts(last);  // the final mesh's lines, cut by the worker
  }
  const QString what = status == AVM_OK ? "fit done" : (status == AVM_ERR_CANCELLED ? "fit cancelled" : "fit failed");
  progress_->setFormat(what);
  if (status == AVM_OK) progress_->setValue(1000);
  if (status != AVM_OK && status != AVM_ERR_CANCELLED) fail(message);
  stats_.finishMs = clock.nsecsElapsed() / 1e6;
  // Final drawing, one step per event-loop turn (the probe keeps running until it is on screen):
  // the 3D view with the result (new buffers, edges) over the decimated surfaces, then the 3D view
  // with the full-resolution surfaces again, then the slices.
  auto timed = [this](int step, const std::function<void()>& draw) {
    QElapsedTimer t;
    t.start();
    const double cpu0 = threadCpuMs();
    draw();
    stats_.finalDrawMs[static_cast<size_t>(step)] = t.nsecsElapsed() / 1e6;
    stats_.finalDrawCpuMs[static_cast<size_t>(step)] = threadCpuMs() - cpu0;
  };
  QTimer::singleShot(1, this, [this, timed, haveMeasures, measureStatus, measures, measureWhy] {
    timed(0, [this] { view3d_->renderWindow()->Render(); });
    QTimer::singleShot(1, this, [this, timed, haveMeasures, measureStatus, measures, measureWhy] {
      timed(1, [this] {
        showSurfaceLod(false);
        view3d_->renderWindow()->Render();
      });
      QTimer::singleShot(1, this, [this, timed, haveMeasures, measureStatus, measures, measureWhy] {
        timed(2, [this] {
          for (SliceView* s : slices_) s->render();
        });
        QTimer::singleShot(1, this, [this, haveMeasures, measureStatus, measures, measureWhy] {
          if (haveMeasures)
            showMeasures(measureStatus, *measures, *measureWhy);
          else if (fitted_)
            measureMesh();  // a cancelled or failed fit: the mesh shown now
          QTimer::singleShot(40, this, &MainWindow::finishFitDrawing);
        });
      });
    });
  });
}

void MainWindow::finishFitDrawing() {
  heartbeat_.stop();
  finishing_ = false;
  const QString what = stats_.status == AVM_OK ? "fit done"
                                               : (stats_.status == AVM_ERR_CANCELLED ? "fit cancelled" : "fit failed");
  std::vector<double> gaps = stats_.gapsMs;
  std::sort(gaps.begin(), gaps.end());
  const double p99 = gaps.empty() ? 0.0 : gaps[std::min(gaps.size() - 1, static_cast<size_t>(0.99 * gaps.size()))];
  fitStatus_->setText(QString("%1 in %2 s: %3 progress callbacks, %4 frames drawn (longest step %5 ms, mean frame "
                              "%6 ms), %7 3D renders; event loop: longest gap %8 ms, 99th percentile %9 ms%10%11")
                          .arg(what)
                          .arg(stats_.seconds, 0, 'f', 2)
                          .arg(stats_.callbacks)
                          .arg(stats_.framesDrawn)
                          .arg(stats_.maxFrameMs, 0, 'f', 1)
                          .arg(stats_.meanFrameMs, 0, 'f', 1)
                          .arg(stats_.renders3d)
                          .arg(stats_.maxStallMs, 0, 'f', 1)
                          .arg(p99, 0, 'f', 1)
                          .arg(stats_.cancelLatencyMs >= 0 ? QString(", cancel took %1 ms (solver stopped after %2 ms)")
                                                                 .arg(stats_.cancelLatencyMs, 0, 'f', 0)
                                                                 .arg(stats_.cancelAckMs, 0, 'f', 0)
                                                           : QString())
                          .arg(stats_.message.isEmpty() || stats_.status == AVM_ERR_CANCELLED ? QString()
                                                                                              : "\n" + stats_.message));
  std::fprintf(stderr, "avm-viewer: %s\n", fitStatus_->text().toLocal8Bit().constData());
  emit fitFinished(stats_.status);
}

void MainWindow::fillMetrics(const AvmEvaluation& ev) {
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
    fail("no mesh to save yet (fit or run inference first)");
    return false;
  }
  if (api_->quadmesh_write(ctx_, fitted_, QFile::encodeName(path).constData()) != AVM_OK) {
    fail(QString::fromUtf8(api_->context_message(ctx_)));
    return false;
  }
  statusBar()->showMessage("Saved " + path);
  return true;
}

// What a VTK view shows, read back from VTK's own framebuffer after a fresh render (the native
// window's buffer cannot be read back reliably once it has been swapped).
static QImage vtkViewImage(vtkRenderWindow* window) {
  auto grab = vtkSmartPointer<vtkWindowToImageFilter>::New();
  grab->SetInput(window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->ShouldRerenderOn();
  grab->Update();
  vtkImageData* image = grab->GetOutput();
  int dims[3];
  image->GetDimensions(dims);
  if (dims[0] <= 0 || dims[1] <= 0 || image->GetNumberOfScalarComponents() != 3) return QImage();
  QImage out(dims[0], dims[1], QImage::Format_RGB888);
  const auto* rgb = static_cast<const unsigned char*>(image->GetScalarPointer());
  for (int y = 0; y < dims[1]; ++y)  // VTK's rows run bottom-up
    std::memcpy(out.scanLine(dims[1] - 1 - y), rgb + static_cast<size_t>(3 * dims[0]) * static_cast<size_t>(y),
                static_cast<size_t>(3 * dims[0]));
  return out;
}

bool MainWindow::saveScreenshot(const QString& path) {
  // The VTK views are native OpenGL windows, which QWidget::grab() does not see: paint each
  // view's framebuffer over its place in the grabbed window.
  QPixmap shot = grab();
  {
    QPainter painter(&shot);
    std::vector<VtkView*> views = {view3d_};
    for (SliceView* s : slices_) views.push_back(s->vtkWidget());
    for (VtkView* v : views)
      if (v->isVisible()) painter.drawImage(QRect(v->mapTo(this, QPoint(0, 0)), v->size()), vtkViewImage(v->renderWindow()));
  }
  const bool ok = shot.save(path, "PNG");
  if (!ok) fail(path + ": cannot write the screenshot");
  return ok;
}

}  // namespace avm
