#include "SegmentationWorker.h"

#include <QDir>
#include <QFile>

namespace avm {

bool cutPlanesFromRims(const AvmPluginApi* api, const std::vector<double>& inflow, const std::vector<double>& outflow,
                       std::array<AvmCutPlane, 2>* planes) {
  AvmContext* scratch = api->context_create();  // the message of a rim that spans no plane is not shown
  const bool ok = scratch && api->surfaces_cut_planes_from_rims(scratch, inflow.size() / 3, inflow.data(), outflow.size() / 3,
                                                                outflow.data(), planes->data()) == AVM_OK;
  api->context_destroy(scratch);
  return ok;
}

SegmentationWorker::SegmentationWorker(const AvmPluginApi* api, SegmentationRequest request)
    : api_(api), request_(std::move(request)) {}

SegmentationWorker::~SegmentationWorker() {
  for (AvmSurface* s : result_.surfaces) api_->surface_destroy(s);
}

QString SegmentationWorker::stage() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return QString::fromStdString(stage_);
}

SegmentationResult SegmentationWorker::takeResult() {
  SegmentationResult r = result_;
  result_.surfaces.fill(nullptr);
  return r;
}

int SegmentationWorker::onProgress(void* self, double fraction, const char* stage) {
  auto* w = static_cast<SegmentationWorker*>(self);
  w->fraction_.store(fraction);
  {
    std::lock_guard<std::mutex> lock(w->mutex_);
    w->stage_ = stage ? stage : "";
  }
  emit w->progressed();
  return w->cancel_.load() ? 1 : 0;
}

void SegmentationWorker::run() {
  AvmContext* ctx = api_->context_create();
  const QByteArray path = QFile::encodeName(request_.path);
  // The library's messages name the label or segment; the file is named here when they do not.
  auto message = [&](const char* text) {
    const QString m = QString::fromUtf8(text);
    return m.contains(request_.path) ? m : request_.path + ": " + m;
  };
  AvmSegmentation* seg = nullptr;
  AvmStatus st = api_->segmentation_read(ctx, path.constData(), &request_.map, &seg);
  if (st != AVM_OK) result_.message = message(api_->context_message(ctx));
  AvmSurface* out[AVM_SEG_STRUCTURE_COUNT] = {nullptr, nullptr, nullptr, nullptr};
  if (st == AVM_OK) {
    for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s)
      result_.sources[static_cast<size_t>(s)] = QString::fromUtf8(api_->segmentation_source(seg, s));
    AvmSurfacesParams params;
    api_->surfaces_params_default(&params);
    params.n_planes = request_.nPlanes;
    for (int k = 0; k < request_.nPlanes && k < 2; ++k) params.planes[k] = request_.planes[static_cast<size_t>(k)];
    params.progress = &SegmentationWorker::onProgress;
    params.progress_user = this;
    st = api_->surfaces_extract(ctx, seg, &params, out, &result_.report);
    if (st == AVM_ERR_CANCELLED) result_.message = request_.path + ": cancelled";
    else if (st != AVM_OK) result_.message = message(api_->context_message(ctx));
  }
  if (st == AVM_OK && !QDir().mkpath(request_.outDir)) {
    st = AVM_ERR_IO;
    result_.message = request_.outDir + ": cannot create the folder";
  }
  for (int s = 0; st == AVM_OK && s < AVM_SEG_STRUCTURE_COUNT; ++s) {
    const QString file = QDir(request_.outDir).filePath(QString::fromUtf8(api_->seg_structure_name(s)) + ".vtp");
    st = api_->surface_write(ctx, out[s], QFile::encodeName(file).constData());  // temporary file + rename
    if (st != AVM_OK) result_.message = QString::fromUtf8(api_->context_message(ctx));
    result_.paths[static_cast<size_t>(s)] = file;
  }
  if (st == AVM_OK) {
    for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s) result_.surfaces[static_cast<size_t>(s)] = out[s];
  } else {
    for (AvmSurface* s : out) api_->surface_destroy(s);
  }
  result_.status = static_cast<int>(st);
  api_->segmentation_destroy(seg);
  api_->context_destroy(ctx);
  emit finished();
}

}  // namespace avm
