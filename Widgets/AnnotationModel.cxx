#include "AnnotationModel.h"

#include <QDir>
#include <QFile>

namespace avm {

AnnotationModel::AnnotationModel(const AvmPluginApi* api, QObject* parent)
    : QObject(parent), api_(api), ctx_(api->context_create()) {}

AnnotationModel::~AnnotationModel() { api_->context_destroy(ctx_); }

QString AnnotationModel::curveName(int index) const { return QString::fromUtf8(api_->fit_curve_name(index)); }

bool AnnotationModel::curveClosed(int index) {
  return index == AVM_FIT_CURVE_WALL_INFLOW || index == AVM_FIT_CURVE_WALL_OUTFLOW;
}

int AnnotationModel::curveComponent(int index) {
  if (index < AVM_FIT_CURVE_ATTACHMENT0) return AVM_COMPONENT_WALL;
  if (index < AVM_FIT_CURVE_FREE_EDGE0) return AVM_COMPONENT_LEAFLET0 + (index - AVM_FIT_CURVE_ATTACHMENT0);
  return AVM_COMPONENT_LEAFLET0 + (index - AVM_FIT_CURVE_FREE_EDGE0);
}

QColor AnnotationModel::curveColor(int index) {
  static const QColor colors[AVM_FIT_CURVE_COUNT] = {
      QColor(255, 220, 0), QColor(255, 120, 0),  QColor(0, 200, 255), QColor(0, 255, 120),
      QColor(255, 0, 200), QColor(120, 160, 255), QColor(160, 255, 60), QColor(255, 90, 120)};
  return colors[index % AVM_FIT_CURVE_COUNT];
}

QColor AnnotationModel::componentColor(int component) {
  static const QColor colors[AVM_COMPONENT_COUNT] = {QColor(216, 101, 79), QColor(241, 214, 145),
                                                     QColor(177, 122, 101), QColor(111, 184, 210)};
  return colors[component % AVM_COMPONENT_COUNT];
}

const char* AnnotationModel::landmarkLabel(int index) {
  static const char* labels[AVM_VALVE_LANDMARK_COUNT] = {"H0", "H1", "H2", "C01", "C12", "C20"};
  return (index >= 0 && index < AVM_VALVE_LANDMARK_COUNT) ? labels[index] : nullptr;
}

bool AnnotationModel::curveDone(int index) const {
  return curve(index).nodes.size() >= (curveClosed(index) ? 3u : 2u);
}

bool AnnotationModel::allDone() const {
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i)
    if (!curveDone(i)) return false;
  return true;
}

void AnnotationModel::commit(const AnnotationState& next, int what) {
  if (next == state_) return;
  undo_.push_back(state_);
  redo_.clear();
  const AnnotationState before = state_;
  state_ = next;
  ++edits_;
  autosave(before, what);
  emit changed(what);
}

void AnnotationModel::setCurve(int index, const std::vector<Point3>& nodes, const std::vector<Point3>& path) {
  if (index < 0 || index >= AVM_FIT_CURVE_COUNT) return;
  AnnotationState next = state_;
  next.curves[static_cast<size_t>(index)].nodes = nodes;
  next.curves[static_cast<size_t>(index)].path = path.empty() ? nodes : path;
  commit(next, index);
}

void AnnotationModel::setCurvePath(int index, const std::vector<Point3>& path) {
  if (index < 0 || index >= AVM_FIT_CURVE_COUNT) return;
  state_.curves[static_cast<size_t>(index)].path = path;
  emit changed(index);
}

void AnnotationModel::setLandmark(const std::string& label, const Point3& position) {
  AnnotationState next = state_;
  next.landmarks[label] = position;
  commit(next, LandmarksChanged);
}

void AnnotationModel::removeLandmark(const std::string& label) {
  AnnotationState next = state_;
  next.landmarks.erase(label);
  commit(next, LandmarksChanged);
}

void AnnotationModel::undo() {
  if (undo_.empty()) return;
  const AnnotationState before = state_;
  redo_.push_back(state_);
  state_ = undo_.back();
  undo_.pop_back();
  ++edits_;
  autosave(before, AllChanged);
  emit changed(AllChanged);
}

void AnnotationModel::redo() {
  if (redo_.empty()) return;
  const AnnotationState before = state_;
  undo_.push_back(state_);
  state_ = redo_.back();
  redo_.pop_back();
  ++edits_;
  autosave(before, AllChanged);
  emit changed(AllChanged);
}

bool AnnotationModel::writeCurve(const QString& dir, int index, QString* error) const {
  const QString path = QDir(dir).filePath(curveName(index) + ".mrk.json");
  const CurveAnnotation& c = curve(index);
  if (c.nodes.size() < 2) {  // nothing to store: no file (removal is atomic)
    QFile::remove(path);
    return true;
  }
  std::vector<double> xyz;
  for (const Point3& p : c.nodes) xyz.insert(xyz.end(), p.begin(), p.end());
  const QByteArray name = curveName(index).toUtf8();
  AvmPolyline* line = api_->polyline_create(ctx_, name.constData(), c.nodes.size(), xyz.data(),
                                            curveClosed(index) && c.nodes.size() >= 3);
  AvmStatus st = line ? api_->markups_write_curve(ctx_, line, QFile::encodeName(path).constData()) : AVM_ERR_INVALID_ARGUMENT;
  api_->polyline_destroy(line);
  if (st != AVM_OK && error) *error = QString::fromUtf8(api_->context_message(ctx_));
  return st == AVM_OK;
}

bool AnnotationModel::writeLandmarks(const QString& dir, QString* error) const {
  const QString path = QDir(dir).filePath("landmarks.mrk.json");
  if (state_.landmarks.empty()) {
    QFile::remove(path);
    return true;
  }
  AvmLandmarks* lm = api_->landmarks_create(ctx_);
  AvmStatus st = lm ? AVM_OK : AVM_ERR_NO_MEMORY;
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT && st == AVM_OK; ++i) {  // canonical order
    auto it = state_.landmarks.find(landmarkLabel(i));
    if (it != state_.landmarks.end()) st = api_->landmarks_set(ctx_, lm, it->first.c_str(), it->second.data());
  }
  if (st == AVM_OK) st = api_->markups_write_landmarks(ctx_, lm, "landmarks", QFile::encodeName(path).constData());
  api_->landmarks_destroy(lm);
  if (st != AVM_OK && error) *error = QString::fromUtf8(api_->context_message(ctx_));
  return st == AVM_OK;
}

bool AnnotationModel::save(const QString& dir, QString* error) const {
  if (!QDir().mkpath(dir)) {
    if (error) *error = dir + ": cannot create the folder";
    return false;
  }
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i)
    if (!writeCurve(dir, i, error)) return false;
  return writeLandmarks(dir, error);
}

bool AnnotationModel::load(const QString& dir, QString* error) {
  AnnotationState next;
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
    const QString path = QDir(dir).filePath(curveName(i) + ".mrk.json");
    if (!QFile::exists(path)) continue;
    AvmPolyline* line = nullptr;
    if (api_->markups_read_curve(ctx_, QFile::encodeName(path).constData(), &line) != AVM_OK) {
      if (error) *error = QString::fromUtf8(api_->context_message(ctx_));
      return false;
    }
    const double* xyz = api_->polyline_points(line);
    CurveAnnotation& c = next.curves[static_cast<size_t>(i)];
    for (size_t k = 0; k < api_->polyline_point_count(line); ++k)
      c.nodes.push_back({xyz[3 * k], xyz[3 * k + 1], xyz[3 * k + 2]});
    c.path = c.nodes;
    api_->polyline_destroy(line);
  }
  const QString lmPath = QDir(dir).filePath("landmarks.mrk.json");
  if (QFile::exists(lmPath)) {
    AvmLandmarks* lm = nullptr;
    if (api_->markups_read_landmarks(ctx_, QFile::encodeName(lmPath).constData(), &lm) != AVM_OK) {
      if (error) *error = QString::fromUtf8(api_->context_message(ctx_));
      return false;
    }
    for (size_t k = 0; k < api_->landmarks_count(lm); ++k) {
      Point3 p;
      const char* label = api_->landmarks_get(lm, k, p.data());
      if (label) next.landmarks[label] = p;
    }
    api_->landmarks_destroy(lm);
  }
  state_ = next;
  undo_.clear();
  redo_.clear();
  emit changed(AllChanged);
  return true;
}

void AnnotationModel::setAutosaveDirectory(const QString& dir) {
  autosaveDir_ = dir;
  if (!dir.isEmpty()) {
    QDir().mkpath(dir);
    autosave(AnnotationState(), AllChanged);
  }
}

void AnnotationModel::autosave(const AnnotationState& before, int what) {
  if (autosaveDir_.isEmpty()) return;
  QString err;
  bool ok = true;
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
    const bool touched = (what == i) || (what == AllChanged && !(before.curves[static_cast<size_t>(i)] ==
                                                                  state_.curves[static_cast<size_t>(i)]));
    if (touched || (what == AllChanged && before == AnnotationState())) ok = writeCurve(autosaveDir_, i, &err) && ok;
  }
  if (what == LandmarksChanged || (what == AllChanged && before.landmarks != state_.landmarks) ||
      (what == AllChanged && before == AnnotationState()))
    ok = writeLandmarks(autosaveDir_, &err) && ok;
  if (!ok) lastError_ = err;
}

}  // namespace avm
