#include "FittingPanel.h"

#include "AvmVtkConvert.h"
#include "LiveFitView.h"
#include "SliceView.h"

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkRenderWindow.h>

#include <QCheckBox>
#include <QComboBox>
#include <QFile>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>
#include <QTableWidget>
#include <QThread>
#include <QVBoxLayout>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <functional>
#include <memory>

namespace avm {

// CPU time of the calling thread (ms): with LP_NUM_THREADS=0 Mesa's llvmpipe rasterises in the
// GUI thread, so this is what a redraw costs when the thread has a core to itself.
static double threadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

FittingPanel::FittingPanel(ViewerScene* scene, QWidget* parent) : QWidget(parent), scene_(scene), api_(scene->api()) {
  auto* layout = new QVBoxLayout(this);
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
    scene_->renderAll();
  });
  table_ = new QTableWidget(AVM_REGION_COUNT, 6);
  table_->setObjectName("metricsTable");
  table_->setHorizontalHeaderLabels({"region", "chamfer", "Hausdorff", "mesh->target", "inverted", "min SJ"});
  table_->verticalHeader()->hide();
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  table_->setMinimumHeight(170);
  layout->addWidget(table_);
  qualityLabel_ = new QLabel("");
  qualityLabel_->setObjectName("fitQuality");
  qualityLabel_->setWordWrap(true);
  qualityLabel_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  layout->addWidget(qualityLabel_);
  highlight_ = new QCheckBox("Highlight failing quads");
  highlight_->setObjectName("highlightFailing");
  highlight_->setEnabled(false);
  layout->addWidget(highlight_);
  connect(highlight_, &QCheckBox::toggled, this, [this](bool on) { setHighlightFailing(on); });
  connect(runFit_, &QPushButton::clicked, this, [this] { startFit(); });
  connect(cancelFit_, &QPushButton::clicked, this, &FittingPanel::cancelFit);
  connect(scene_, &ViewerScene::busyChanged, this, &FittingPanel::updateRunEnabled);
  // A mesh from elsewhere (inference, a file) is shown by component first.
  connect(scene_, &ViewerScene::currentMeshChanged, this, [this](const QString& source) {
    if (source == "fit") return;
    // a mesh from elsewhere is checked against the same guarantees (no targets: no placement)
    AvmFitQuality q;
    const bool ok = scene_->currentMesh() && api_->fit_quality(scene_->context(), scene_->currentMesh(), &q) == AVM_OK;
    highlight_->blockSignals(true);
    highlight_->setChecked(false);
    highlight_->blockSignals(false);
    showQuality(ok ? &q : nullptr);
    colorMode_->blockSignals(true);
    colorMode_->setCurrentText("component");
    colorMode_->blockSignals(false);
  });
  // Count completed 3D renders (the live-fit test checks the view was redrawn during a fit).
  auto renderCounter = vtkSmartPointer<vtkCallbackCommand>::New();
  renderCounter->SetClientData(this);
  renderCounter->SetCallback([](vtkObject*, unsigned long, void* self, void*) {
    auto* p = static_cast<FittingPanel*>(self);
    if (p->thread_) ++p->stats_.renders3d;
  });
  scene_->view3d()->renderWindow()->AddObserver(vtkCommand::EndEvent, renderCounter);
  heartbeat_.setInterval(10);
  heartbeat_.setTimerType(Qt::PreciseTimer);
  connect(&heartbeat_, &QTimer::timeout, this, [this] {
    const qint64 now = beatClock_.nsecsElapsed();
    const double gapMs = (now - lastBeat_) / 1e6;
    if (gapMs > stats_.maxStallMs) stats_.maxStallMs = gapMs;
    stats_.gapsMs.push_back(gapMs);
    lastBeat_ = now;
  });
}

FittingPanel::~FittingPanel() {
  if (worker_) worker_->requestCancel();
  if (thread_) {
    thread_->quit();
    thread_->wait();
  }
  delete worker_;
}

void FittingPanel::showQuality(const AvmFitQuality* q) {
  haveQuality_ = q != nullptr;
  if (q) quality_ = *q;
  highlight_->setEnabled(haveQuality_);
  qualityLabel_->setText(qualityText());
}

QString FittingPanel::qualityText() const {
  if (!haveQuality_) return QString();
  char buf[4096];
  api_->fit_quality_describe(&quality_, buf, sizeof buf);
  const AvmFitQuality& q = quality_;
  QString aspect;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) aspect += QString(c ? " / %1" : "%1").arg(q.aspect_median[c], 0, 'f', 2);
  return QString("<b>%1</b><br>%2 of %3 quads inverted, %4 folded; %5 % with every corner angle in [%6, %7] deg "
                 "(bar %8 %); median aspect ratio %9 (wall / leaflets; bar %10)%11<br><small>%12</small>")
      .arg(q.meets ? "A valid FE surface: every guarantee holds" : "NOT a valid FE surface")
      .arg(q.inverted)
      .arg(q.quads)
      .arg(q.folded)
      .arg(100.0 * q.angle_share, 0, 'f', 2)
      .arg(AVM_FIT_ANGLE_MIN)
      .arg(AVM_FIT_ANGLE_MAX)
      .arg(100.0 * AVM_FIT_ANGLE_SHARE)
      .arg(aspect)
      .arg(AVM_FIT_ASPECT_MEDIAN)
      .arg(q.placement_checked ? QString("; %1 nodes off their surface, %2 off their curve").arg(q.off_surface).arg(q.off_curve)
                               : QString())
      .arg(QString::fromUtf8(buf).toHtmlEscaped());
}

void FittingPanel::setHighlightFailing(bool on) {
  if (highlight_->isChecked() != on) {
    highlight_->setChecked(on);  // re-enters through toggled
    return;
  }
  const AvmQuadMesh* mesh = scene_->currentMesh();
  if (!on || !mesh || !haveQuality_) {
    applyColorMode();
    scene_->renderAll();
    return;
  }
  const size_t nq = api_->quadmesh_quad_count(mesh);
  std::vector<double> fail(nq, 0.0), sj(nq), lo(nq), hi(nq);
  if (api_->quad_quality(scene_->context(), mesh, AVM_QUAD_SCALED_JACOBIAN, sj.data()) == AVM_OK &&
      api_->quad_quality(scene_->context(), mesh, AVM_QUAD_MIN_ANGLE, lo.data()) == AVM_OK &&
      api_->quad_quality(scene_->context(), mesh, AVM_QUAD_MAX_ANGLE, hi.data()) == AVM_OK)
    for (size_t k = 0; k < nq; ++k)
      if (sj[k] <= 0 || lo[k] < AVM_FIT_ANGLE_MIN || hi[k] > AVM_FIT_ANGLE_MAX) fail[k] = 1.0;
  for (size_t i = 0; i < quality_.issue_count; ++i)
    if (quality_.issues[i].quad >= 0 && static_cast<size_t>(quality_.issues[i].quad) < nq) fail[static_cast<size_t>(quality_.issues[i].quad)] = 2.0;
  scene_->fitView()->colorByScalars("failing quads (2: worst listed)", fail, false, 0.0, 2.0);
  scene_->renderAll();
}

void FittingPanel::updateRunEnabled() { runFit_->setEnabled(!thread_ && !scene_->inferenceBusy()); }

bool FittingPanel::startFit() {
  if (thread_ || finishing_) return false;
  // The event-loop probe starts with the click: everything below counts as GUI time.
  stats_ = FitRunStats();
  beatClock_.start();
  lastBeat_ = 0;
  fitClock_.start();
  if (scene_->surfacesBusy()) {
    scene_->fail("surfaces are being extracted from a segmentation: wait for them before fitting");
    return false;
  }
  if (!scene_->templateMesh() || !scene_->surface(0)) {
    scene_->fail("open a case (surfaces and template) before fitting");
    return false;
  }
  if (!scene_->model()->allDone()) {
    scene_->fail("every boundary curve must be drawn before fitting (see the Annotation list)");
    return false;
  }
  // A snapshot of what the worker needs; it reads the surfaces and builds the targets itself.
  FitInput input;
  for (size_t c = 0; c < AVM_COMPONENT_COUNT; ++c) input.surfacePaths[c] = QFile::encodeName(scene_->surfacePath(static_cast<int>(c))).toStdString();
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
    const CurveAnnotation& c = scene_->model()->curve(i);
    for (const Point3& p : c.path) input.curves[static_cast<size_t>(i)].insert(input.curves[static_cast<size_t>(i)].end(), p.begin(), p.end());
    input.closed[static_cast<size_t>(i)] = AnnotationModel::curveClosed(i);
  }
  for (const auto& kv : scene_->model()->state().landmarks) input.landmarks[kv.first] = kv.second;
  input.source = scene_->caseDir().toStdString() + " (annotations in the viewer)";
  AvmQuadMesh* templ = api_->quadmesh_clone(scene_->context(), scene_->templateMesh());
  if (!templ) {
    scene_->fail(QString::fromUtf8(api_->context_message(scene_->context())));
    return false;
  }
  scene_->fitView()->setMesh(quadMeshToPolyData(*api_, scene_->templateMesh()));
  scene_->fitView()->setEdgesVisible(false);  // the live mesh: faces only (edges are a second pass per redraw)
  for (size_t a = 0; a < 3; ++a) {
    scene_->sliceViews()[a]->setCutInput(scene_->meshCutId(static_cast<int>(a)), scene_->fitView()->mesh());
    scene_->sliceViews()[a]->setCutVisible(scene_->meshCutId(static_cast<int>(a)), true);
  }
  colorMode_->blockSignals(true);
  colorMode_->setCurrentText("component");
  colorMode_->blockSignals(false);
  scene_->showSurfaceLod(true);
  worker_ = new FitWorker(api_, templ, scene_->fitView()->mesh(), std::move(input), scene_->slicePlanes());
  thread_ = new QThread(this);
  worker_->moveToThread(thread_);
  connect(thread_, &QThread::started, worker_, &FitWorker::run);
  connect(worker_, &FitWorker::frameReady, this, &FittingPanel::onFrameReady, Qt::QueuedConnection);
  connect(worker_, &FitWorker::finished, this, &FittingPanel::onFitFinished, Qt::QueuedConnection);
  for (SliceView* s : scene_->sliceViews())
    connect(s, &SliceView::planeChanged, worker_, [this] {
      if (worker_) worker_->setPlanes(scene_->slicePlanes());
    }, Qt::DirectConnection);
  scene_->setFitBusy(true);
  cancelFit_->setEnabled(true);
  progress_->setValue(0);
  progress_->setFormat("starting");
  heartbeat_.start();
  thread_->start();
  stats_.startMs = fitClock_.nsecsElapsed() / 1e6;
  return true;
}

void FittingPanel::cancelFit() {
  if (!worker_) return;
  cancelClock_.start();
  worker_->requestCancel();
  progress_->setFormat("cancelling...");
}

void FittingPanel::onFrameReady() {
  if (!worker_ || frameStep_ >= 0) return;  // a frame is being drawn: its end looks for the next
  frameStep_ = 0;
  QTimer::singleShot(0, this, &FittingPanel::frameStep);
}

void FittingPanel::applyFrameCuts(const FitFrame& f) {
  const std::array<CutPlane, 3> now = scene_->slicePlanes();
  for (size_t a = 0; a < 3; ++a) {
    const int id = scene_->meshCutId(static_cast<int>(a));
    scene_->sliceViews()[a]->setCutInput(id, scene_->fitView()->mesh());
    // the worker's lines when they were cut on the plane shown now, else the view cuts itself
    scene_->sliceViews()[a]->setCutLines(id, f.cuts[a] && f.planes[a] == now[a] ? f.cuts[a].GetPointer() : nullptr);
  }
}

// One live-fit frame in two event-loop turns: step 0 takes the newest prepared frame (points and
// slice lines built by the worker) and redraws the 3D view, step 1 the three slice views. No
// pipeline work is left for the GUI thread but the OpenGL upload and drawing, and Qt composes
// the window between the two steps, so no single event holds the loop for a whole frame.
void FittingPanel::frameStep() {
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
    scene_->fitView()->swapPoints(frame_.points);
    progress_->setValue(static_cast<int>(std::lround(1000.0 * frame_.fraction)));
    progress_->setFormat(QString("stage %1 %2, iteration %3, cost %4")
                             .arg(frame_.stage)
                             .arg(frame_.stageName)
                             .arg(frame_.iteration)
                             .arg(frame_.cost, 0, 'g', 4));
    scene_->view3d()->renderWindow()->Render();
  } else {
    applyFrameCuts(frame_);
    for (SliceView* s : scene_->sliceViews()) s->render();
  }
  const double ms = clock.nsecsElapsed() / 1e6;
  stats_.maxFrameMs = std::max(stats_.maxFrameMs, ms);
  frameMs_ += ms;
  if (++frameStep_ <= 1) {
    // after a short breath, so that Qt composes the 3D view and input is handled in between
    QTimer::singleShot(1, this, &FittingPanel::frameStep);
    return;
  }
  stats_.meanFrameMs = (stats_.meanFrameMs * stats_.framesDrawn + frameMs_) / (stats_.framesDrawn + 1);
  ++stats_.framesDrawn;
  // The next frame, if the worker made one meanwhile: no sooner than 30 ms, which leaves the
  // loop free for input and the solver the CPU between frames.
  frameStep_ = 0;
  QTimer::singleShot(30, this, &FittingPanel::frameStep);
}

void FittingPanel::onFitFinished(int status, const QString& message) {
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
  AvmFitQuality fitQuality;
  const bool haveFitQuality = result && worker_->quality(&fitQuality);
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
  scene_->setFitBusy(false);
  cancelFit_->setEnabled(false);
  if (result) {
    scene_->adoptFitResult(result);
    scene_->fitView()->updatePoints(api_->quadmesh_points(result), api_->quadmesh_point_count(result));
    if (haveEval) fillMetrics(ev);
    else
      for (int r = 0; r < AVM_REGION_COUNT; ++r)
        for (int c = 1; c < table_->columnCount(); ++c) table_->setItem(r, c, new QTableWidgetItem("-"));
  }
  highlight_->blockSignals(true);
  highlight_->setChecked(false);
  highlight_->blockSignals(false);
  showQuality(haveFitQuality ? &fitQuality : nullptr);
  if (haveFitQuality && !fitQuality.meets) scene_->status("The fitted mesh is not a valid FE surface: " + qualityText());
  scene_->fitView()->setEdgesVisible(true);
  for (size_t a = 0; a < 3; ++a) scene_->sliceViews()[a]->setCutInput(scene_->meshCutId(static_cast<int>(a)), scene_->fitView()->mesh());
  if (haveLast) {
    applyFrameCuts(last);  // the final mesh's lines, cut by the worker
  }
  const QString what = status == AVM_OK ? "fit done" : (status == AVM_ERR_CANCELLED ? "fit cancelled" : "fit failed");
  progress_->setFormat(what);
  if (status == AVM_OK) progress_->setValue(1000);
  if (status != AVM_OK && status != AVM_ERR_CANCELLED) scene_->fail(message);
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
    timed(0, [this] { scene_->view3d()->renderWindow()->Render(); });
    QTimer::singleShot(1, this, [this, timed, haveMeasures, measureStatus, measures, measureWhy] {
      timed(1, [this] {
        scene_->showSurfaceLod(false);
        scene_->view3d()->renderWindow()->Render();
      });
      QTimer::singleShot(1, this, [this, timed, haveMeasures, measureStatus, measures, measureWhy] {
        timed(2, [this] {
          for (SliceView* s : scene_->sliceViews()) s->render();
        });
        QTimer::singleShot(1, this, [this, haveMeasures, measureStatus, measures, measureWhy] {
          if (haveMeasures)
            emit measuresReady(static_cast<int>(measureStatus), *measures, *measureWhy);
          else if (scene_->currentMesh())
            emit measureRequested();  // a cancelled or failed fit: the mesh shown now
          QTimer::singleShot(40, this, &FittingPanel::finishFitDrawing);
        });
      });
    });
  });
}

void FittingPanel::finishFitDrawing() {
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

void FittingPanel::fillMetrics(const AvmEvaluation& ev) {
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

void FittingPanel::setColorMode(const QString& mode) { colorMode_->setCurrentText(mode); }

void FittingPanel::applyColorMode() {
  const AvmQuadMesh* mesh = scene_->currentMesh();
  const QString mode = colorMode_->currentText();
  if (!mesh || mode == "component") {
    scene_->fitView()->colorByComponent();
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
      if (!ids.empty() && api_->distances_to_surface(scene_->context(), scene_->surface(c), ids.size(), pts.data(),
                                                     d.data()) == AVM_OK)
        for (size_t k = 0; k < ids.size(); ++k) dist[ids[k]] = d[k];
    }
    scene_->fitView()->colorByScalars("distance to target (mm)", dist, true, 0.0, 0.5);
    return;
  }
  for (int m = 0; m < AVM_QUAD_METRIC_COUNT; ++m) {
    if (mode != api_->quad_metric_name(static_cast<AvmQuadMetric>(m))) continue;
    std::vector<double> v(nq);
    if (api_->quad_quality(scene_->context(), mesh, static_cast<AvmQuadMetric>(m), v.data()) != AVM_OK) {
      scene_->fail(QString::fromUtf8(api_->context_message(scene_->context())));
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
    scene_->fitView()->colorByScalars(mode.toStdString(), v, false, lo, hi);
  }
}

}  // namespace avm
