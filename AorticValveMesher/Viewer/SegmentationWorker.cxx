#include "SegmentationWorker.h"

#include <QDir>
#include <QFile>

#include <cmath>

namespace avm {

static bool curvePlane(const std::vector<double>& x, double centre[3], double normal[3]) {
  const size_t n = x.size() / 3;
  for (int k = 0; k < 3; ++k) centre[k] = normal[k] = 0;
  for (size_t i = 0; i < n; ++i) {
    const double* a = x.data() + 3 * i;
    const double* b = x.data() + 3 * ((i + 1) % n);
    normal[0] += (a[1] - b[1]) * (a[2] + b[2]);
    normal[1] += (a[2] - b[2]) * (a[0] + b[0]);
    normal[2] += (a[0] - b[0]) * (a[1] + b[1]);
    for (int k = 0; k < 3; ++k) centre[k] += a[k] / static_cast<double>(n);
  }
  const double len = std::sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
  if (!(len > 0)) return false;
  for (int k = 0; k < 3; ++k) normal[k] /= len;
  return true;
}

bool cutPlanesFromRims(const std::vector<double>& inflow, const std::vector<double>& outflow,
                       std::array<AvmCutPlane, 2>* planes) {
  double ci[3], ni[3], co[3], no[3];
  if (inflow.size() < 9 || outflow.size() < 9 || !curvePlane(inflow, ci, ni) || !curvePlane(outflow, co, no)) return false;
  const double dir[3] = {co[0] - ci[0], co[1] - ci[1], co[2] - ci[2]};
  const double si = ni[0] * dir[0] + ni[1] * dir[1] + ni[2] * dir[2];
  const double so = no[0] * dir[0] + no[1] * dir[1] + no[2] * dir[2];
  for (int k = 0; k < 3; ++k) {
    (*planes)[0].point[k] = ci[k];
    (*planes)[0].normal[k] = si >= 0 ? ni[k] : -ni[k];  // towards the outflow
    (*planes)[1].point[k] = co[k];
    (*planes)[1].normal[k] = so <= 0 ? no[k] : -no[k];  // towards the inflow
  }
  return true;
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
