// The annotation a user makes for one case: the eight target boundary curves (control
// nodes + the geodesic path between them) and the six valve landmarks, with undo/redo,
// Slicer markups (.mrk.json) save/load through the logic module, and autosave after every edit.
#pragma once

#include <avm/avm_plugin.h>

#include <QColor>
#include <QObject>
#include <QString>

#include <array>
#include <map>
#include <string>
#include <vector>

namespace avm {

using Point3 = std::array<double, 3>;

struct CurveAnnotation {
  std::vector<Point3> nodes;  // control points the user placed (what .mrk.json stores)
  std::vector<Point3> path;   // nodes joined by geodesic paths on the surface (what the fit uses)
  bool operator==(const CurveAnnotation& o) const { return nodes == o.nodes; }
};

struct AnnotationState {
  std::array<CurveAnnotation, AVM_FIT_CURVE_COUNT> curves;
  std::map<std::string, Point3> landmarks;  // label (H0 .. C20) -> LPS position
  bool operator==(const AnnotationState& o) const { return curves == o.curves && landmarks == o.landmarks; }
};

class AnnotationModel : public QObject {
  Q_OBJECT
 public:
  enum { LandmarksChanged = -1, AllChanged = -2 };
  explicit AnnotationModel(const AvmPluginApi* api, QObject* parent = nullptr);
  ~AnnotationModel() override;

  // The eight curves in the logic module's canonical order (avm_fit_curve_name()).
  QString curveName(int index) const;
  static bool curveClosed(int index);      // the wall rims are loops
  static int curveComponent(int index);    // surface the curve is drawn on (AVM_COMPONENT_*)
  static QColor curveColor(int index);
  static QColor componentColor(int component);
  static const char* landmarkLabel(int index);  // H0 H1 H2 C01 C12 C20

  const AnnotationState& state() const { return state_; }
  const CurveAnnotation& curve(int index) const { return state_.curves.at(static_cast<size_t>(index)); }
  bool curveDone(int index) const;
  bool allDone() const;

  // Edits: each is one undo step and triggers an autosave. Setting the current value is a no-op.
  void setCurve(int index, const std::vector<Point3>& nodes, const std::vector<Point3>& path);
  void setLandmark(const std::string& label, const Point3& position);
  void removeLandmark(const std::string& label);
  // Replace the geodesic path of a curve without an undo step (it is derived from the nodes).
  void setCurvePath(int index, const std::vector<Point3>& path);

  bool canUndo() const { return !undo_.empty(); }
  bool canRedo() const { return !redo_.empty(); }
  void undo();
  void redo();
  int editCount() const { return edits_; }

  // <dir>/<curve>.mrk.json for every non-empty curve, <dir>/landmarks.mrk.json for the landmarks.
  bool save(const QString& dir, QString* error) const;
  // Read whichever of those files exist (clears undo history). Paths become the nodes until
  // the curve widget recomputes them.
  bool load(const QString& dir, QString* error);

  // Autosave: after every edit (and now) the changed files are written atomically into dir.
  void setAutosaveDirectory(const QString& dir);
  QString autosaveDirectory() const { return autosaveDir_; }
  QString lastError() const { return lastError_; }

 signals:
  void changed(int what);  // curve index, LandmarksChanged or AllChanged

 private:
  void commit(const AnnotationState& next, int what);
  void autosave(const AnnotationState& before, int what);
  bool writeCurve(const QString& dir, int index, QString* error) const;
  bool writeLandmarks(const QString& dir, QString* error) const;

  const AvmPluginApi* api_;
  AvmContext* ctx_;
  AnnotationState state_;
  std::vector<AnnotationState> undo_, redo_;
  QString autosaveDir_;
  QString lastError_;
  int edits_ = 0;
};

}  // namespace avm
