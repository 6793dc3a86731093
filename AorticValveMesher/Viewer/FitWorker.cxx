#include "FitWorker.h"

#include <QThread>

#include <algorithm>

namespace avm {

FitWorker::FitWorker(const AvmPluginApi* api, AvmQuadMesh* templ, AvmFitTargets* targets)
    : api_(api), templ_(templ), targets_(targets) {}

FitWorker::~FitWorker() {
  api_->quadmesh_destroy(templ_);
  api_->fit_targets_destroy(targets_);
  api_->quadmesh_destroy(result_);
}

int FitWorker::onProgress(void* self, const AvmFitProgress* p) {
  auto* w = static_cast<FitWorker*>(self);
  w->callbacks_.fetch_add(1);
  {
    std::lock_guard<std::mutex> lock(w->mutex_);
    w->latest_.stage = p->stage;
    w->latest_.stageName = QString::fromUtf8(p->stage_name ? p->stage_name : "");
    w->latest_.iteration = p->iteration;
    w->latest_.fraction = p->fraction;
    w->latest_.cost = p->cost_total;
    w->latest_.meanDistance = p->mean_distance;
    if (p->points && p->node_count > 0) w->latest_.points.assign(p->points, p->points + 3 * p->node_count);
    w->fresh_ = true;
  }
  if (!w->pending_.exchange(true)) emit w->frameReady();
  if (!w->cancel_.load()) return 0;
  if (w->cancelAckNs_.load() < 0) w->cancelAckNs_.store(w->cancelClock_.nsecsElapsed());
  return 1;
}

bool FitWorker::takeFrame(FitFrame* frame) {
  pending_.store(false);
  std::lock_guard<std::mutex> lock(mutex_);
  if (!fresh_) return false;
  std::swap(*frame, latest_);
  latest_.points.reserve(frame->points.size());
  fresh_ = false;
  return true;
}

AvmQuadMesh* FitWorker::takeResult() {
  AvmQuadMesh* r = result_;
  result_ = nullptr;
  return r;
}

void FitWorker::run() {
  AvmContext* ctx = api_->context_create();
  AvmFitParams params;
  api_->fit_params_default(&params);
  // Leave a core to the GUI thread (and the software OpenGL rasteriser): with every core busy
  // solving, each redraw of the 3D view takes several times longer and the event loop stalls.
  const int cores = QThread::idealThreadCount();
  params.num_threads = std::max(1, std::min(params.num_threads, cores - 1));
  AvmQuadMesh* out = nullptr;
  const AvmStatus st = api_->fit_run(ctx, templ_, targets_, &params, &FitWorker::onProgress, this, &out);
  result_ = out;
  const QString message = st == AVM_OK ? QString() : QString::fromUtf8(api_->context_message(ctx));
  api_->context_destroy(ctx);
  emit finished(static_cast<int>(st), message);
}

}  // namespace avm
