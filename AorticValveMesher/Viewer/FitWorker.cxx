#include "FitWorker.h"

#include "AvmVtkConvert.h"

#include <QThread>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCutter.h>
#include <vtkFloatArray.h>
#include <vtkPlane.h>
#include <vtkPointData.h>
#include <vtkPoints.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#ifdef __linux__
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

namespace avm {

FitWorker::FitWorker(const AvmPluginApi* api, AvmQuadMesh* templ, vtkPolyData* topology, FitInput input,
                     const std::array<CutPlane, 3>& planes)
    : api_(api), templ_(templ), input_(std::move(input)), planes_(planes) {
  topology_ = vtkSmartPointer<vtkPolyData>::New();
  topology_->DeepCopy(topology);
  topology_->GetPointData()->Initialize();
}

FitWorker::~FitWorker() {
  api_->quadmesh_destroy(templ_);
  api_->quadmesh_destroy(result_);
}

void FitWorker::setPlanes(const std::array<CutPlane, 3>& planes) {
  std::lock_guard<std::mutex> lock(mutex_);
  planes_ = planes;
}

void FitWorker::prepare(const AvmFitProgress* p, const double* xyz, size_t n) {
  QElapsedTimer clock;
  clock.start();
  FitFrame f;
  f.stage = p ? p->stage : 0;
  f.stageName = QString::fromUtf8(p && p->stage_name ? p->stage_name : "");
  f.iteration = p ? p->iteration : 0;
  f.fraction = p ? p->fraction : 1.0;
  f.cost = p ? p->cost_total : 0.0;
  f.meanDistance = p ? p->mean_distance : -1.0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    f.planes = planes_;
  }
  // Float points (what the OpenGL mapper uploads); never modified once handed over.
  f.points = pointsFrom(xyz, n, true);
  // The cuts, on the worker's own polydata (nothing shared with the GUI but the points).
  topology_->SetPoints(f.points);
  for (size_t k = 0; k < 3; ++k) {
    auto plane = vtkSmartPointer<vtkPlane>::New();
    plane->SetOrigin(f.planes[k].origin.data());
    plane->SetNormal(f.planes[k].normal.data());
    auto cutter = vtkSmartPointer<vtkCutter>::New();
    cutter->SetCutFunction(plane);
    cutter->SetInputData(topology_);
    cutter->Update();
    f.cuts[k] = cutter->GetOutput();
  }
  f.prepareMs = clock.nsecsElapsed() / 1e6;
  double prev = maxPrepareMs_.load();
  while (f.prepareMs > prev && !maxPrepareMs_.compare_exchange_weak(prev, f.prepareMs)) {
  }
  framesPrepared_.fetch_add(1);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ready_ = std::move(f);
    haveReady_ = true;
  }
  emit frameReady();
}

int FitWorker::onProgress(void* self, const AvmFitProgress* p) {
  auto* w = static_cast<FitWorker*>(self);
  w->callbacks_.fetch_add(1);
  if (w->cancel_.load()) {
    if (w->cancelAckNs_.load() < 0) w->cancelAckNs_.store(w->cancelClock_.nsecsElapsed());
    return 1;
  }
  // Build a frame only when the GUI has taken the last one: the GUI never falls behind by more
  // than one frame, and the solver spends no time on frames nobody will draw.
  bool wanted;
  {
    std::lock_guard<std::mutex> lock(w->mutex_);
    wanted = !w->haveReady_;
  }
  if (wanted && p->points && p->node_count > 0) w->prepare(p, p->points, p->node_count);
  if (!w->cancel_.load()) return 0;
  if (w->cancelAckNs_.load() < 0) w->cancelAckNs_.store(w->cancelClock_.nsecsElapsed());
  return 1;
}

bool FitWorker::takeFrame(FitFrame* frame) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!haveReady_) return false;
  *frame = std::move(ready_);
  ready_ = FitFrame();
  haveReady_ = false;
  return true;
}

AvmQuadMesh* FitWorker::takeResult() {
  AvmQuadMesh* r = result_;
  result_ = nullptr;
  return r;
}

bool FitWorker::evaluation(AvmEvaluation* out) const {
  if (!haveEval_) return false;
  *out = eval_;
  return true;
}

bool FitWorker::measures(AvmStatus* status, AvmValveMeasures* out, QString* message) const {
  if (!haveMeasures_) return false;
  *status = measureStatus_;
  *out = measures_;
  *message = measureMessage_;
  return true;
}

AvmFitTargets* FitWorker::buildTargets(AvmContext* ctx, QString* message) {
  AvmFitTargets* t = api_->fit_targets_create(ctx);
  if (!t) {
    *message = "out of memory";
    return nullptr;
  }
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    if (api_->surface_read(ctx, input_.surfacePaths[static_cast<size_t>(c)].c_str(), &t->surfaces[c]) != AVM_OK) {
      *message = QString::fromUtf8(api_->context_message(ctx));
      api_->fit_targets_destroy(t);
      return nullptr;
    }
  }
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
    const std::vector<double>& xyz = input_.curves[static_cast<size_t>(i)];
    t->curves[i] = api_->polyline_create(ctx, api_->fit_curve_name(i), xyz.size() / 3, xyz.data(),
                                         input_.closed[static_cast<size_t>(i)] ? 1 : 0);
    if (!t->curves[i]) {
      *message = QString("curve %1: %2").arg(api_->fit_curve_name(i), api_->context_message(ctx));
      api_->fit_targets_destroy(t);
      return nullptr;
    }
  }
  if (!input_.landmarks.empty()) {
    t->landmarks = api_->landmarks_create(ctx);
    for (const auto& kv : input_.landmarks) api_->landmarks_set(ctx, t->landmarks, kv.first.c_str(), kv.second.data());
  }
  std::snprintf(t->source, sizeof t->source, "%s", input_.source.c_str());
  return t;
}

// The solver thread yields the CPU to the GUI thread: on Linux each thread has its own nice
// value, and a thread 10 steps nicer gets about a tenth of a core's time when both want it, so
// a redraw no longer waits for the solver's time slice. (Qt's thread priorities have no effect
// under Linux's normal scheduler.) AVM_FIT_NICE overrides the step (0: same as the GUI).
static void yieldToGui() {
#ifdef __linux__
  int step = 10;
  if (const char* env = std::getenv("AVM_FIT_NICE")) step = std::atoi(env);
  if (step <= 0) return;
  const id_t tid = static_cast<id_t>(syscall(SYS_gettid));
  errno = 0;
  const int now = getpriority(PRIO_PROCESS, tid);
  if (errno == 0) setpriority(PRIO_PROCESS, tid, std::min(19, now + step));  // best effort
#endif
}

void FitWorker::run() {
  yieldToGui();
  AvmContext* ctx = api_->context_create();
  QString message;
  AvmFitTargets* targets = buildTargets(ctx, &message);
  if (!targets) {
    api_->context_destroy(ctx);
    emit finished(static_cast<int>(AVM_ERR_IO), message);
    return;
  }
  AvmFitParams params;
  api_->fit_params_default(&params);
  // Leave a core to the GUI thread (and the software OpenGL rasteriser): with every core busy
  // solving, each redraw of the 3D view takes several times longer and the event loop stalls.
  const int cores = QThread::idealThreadCount();
  params.num_threads = std::max(1, std::min(params.num_threads, cores - 1));
  AvmQuadMesh* out = nullptr;
  const AvmStatus st = api_->fit_run(ctx, templ_, targets, &params, &FitWorker::onProgress, this, &out);
  result_ = out;
  if (st != AVM_OK) message = QString::fromUtf8(api_->context_message(ctx));
  if (result_ && st == AVM_OK) {
    // the final frame (cut on the current planes) and the metrics table, still off the GUI thread
    AvmFitProgress last{};
    last.stage = AVM_FIT_STAGE_COUNT;
    last.stage_name = "done";
    last.fraction = 1.0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      haveReady_ = false;  // the final frame replaces any frame not taken yet
    }
    prepare(&last, api_->quadmesh_points(result_), api_->quadmesh_point_count(result_));
    AvmEvalOptions opt;
    std::memset(&opt, 0, sizeof opt);
    opt.distance_mode = AVM_DISTANCE_POINT_TO_SURFACE;
    opt.compute_quality = 1;
    const AvmSurface* surfs[AVM_COMPONENT_COUNT] = {targets->surfaces[0], targets->surfaces[1], targets->surfaces[2],
                                                     targets->surfaces[3]};
    haveEval_ = api_->evaluate_surfaces(ctx, result_, surfs, targets->landmarks, &opt, &eval_) == AVM_OK;
    if (!haveEval_) message = QString::fromUtf8(api_->context_message(ctx));
    measureStatus_ = api_->measure_valve(ctx, result_, 0.0, &measures_);
    measureMessage_ = measureStatus_ == AVM_OK ? QString() : QString::fromUtf8(api_->context_message(ctx));
    haveMeasures_ = true;
    haveQuality_ = api_->fit_quality_targets(ctx, result_, targets, &quality_) == AVM_OK;
  }
  api_->fit_targets_destroy(targets);
  api_->context_destroy(ctx);
  emit finished(static_cast<int>(st), message);
}

}  // namespace avm
