// The Export panel: the current mesh as .vtp, as an FE mesh (.inp / .feb / .vtu, shells or
// solids, built and written in a worker thread: FeExportWorker.h), its valve measurements
// (table and JSON) and a screenshot of the window.
#pragma once

#include "FeExportWorker.h"
#include "ViewerScene.h"

#include <QElapsedTimer>
#include <QPointer>
#include <QWidget>

#include <array>

class QDoubleSpinBox;
class QLabel;
class QMessageBox;
class QProgressBar;
class QPushButton;
class QRadioButton;
class QSpinBox;
class QTableWidget;
class QThread;

namespace avm {

// What the last FE export did (the GUI tests and the report use it).
struct FeExportStats {
  int status = -1;       // AvmStatus (-1: none finished yet)
  QString path;          // the file asked for
  QString message;       // the error shown (names the file and the fault) when status != AVM_OK
  AvmFeOptions options{};  // what was exported (solid, layers, thickness)
  double seconds = 0;    // wall time from the start to the GUI taking the result
  double buildMs = 0;    // in the worker: avm_fe_mesh_build
  double writeMs = 0;    // in the worker: the writer (temporary file + rename)
};

class ExportPanel : public QWidget {
  Q_OBJECT
 public:
  ExportPanel(ViewerScene* scene, QWidget* parent = nullptr);
  ~ExportPanel() override;

  bool exportMesh(const QString& path);
  // Start the FE export of the current mesh to path (.inp, .feb or .vtu by its suffix) in a
  // worker thread: shells or solids as `solid` says, with the layer count and wall / leaflet
  // thickness of the panel's controls. Returns false, with the reason in the scene's lastError()
  // and the status bar, when it cannot start (no mesh, another suffix, an export running); else
  // true, and feExportFinished() tells the end. Meanwhile the FE export buttons and options are
  // disabled and a busy bar runs; a failure shows a (non-modal) dialog and a status message
  // naming the file and the fault.
  bool exportFe(const QString& path, bool solid);
  bool feExportBusy() const { return exportThread_ != nullptr; }
  const FeExportStats& lastFeExportStats() const { return feStats_; }
  // The FE options the controls give (avm_fe_options_default for the rest; solid from the
  // shell / solid radio buttons).
  AvmFeOptions feOptions() const;
  bool saveScreenshot(const QString& path);
  // Measure the current mesh (avm_measure.h) into the measurements table.
  bool measureMesh();
  // Fill the measurements table from measures taken elsewhere (the fit worker); status != AVM_OK:
  // the mesh was not measurable, `why` says why. A group the mesh cannot give shows its reason.
  bool showMeasures(int status, const AvmValveMeasures& m, const QString& why);
  bool saveMeasurements(const QString& path);
  // With a directory set, the buttons write there under fixed names (mesh.vtp, valve.inp /
  // valve.feb / valve.vtu, measurements.json, screenshot.png) instead of asking with a file
  // dialog (scripted runs and the GUI tests).
  void setExportDirectory(const QString& dir) { exportDir_ = dir; }
  QTableWidget* measureTable() const { return measureTable_; }

 signals:
  void feExportFinished(int status, const QString& path);

 private:
  // The FE choices (thicknesses, layers, shell/solid) from / to the settings.
  void restoreFeSettings();
  void saveFeSettings();
  void onFeExportFinished();
  void setFeControlsEnabled(bool enabled);

  ViewerScene* scene_;
  const AvmPluginApi* api_;
  QString exportDir_;
  QTableWidget* measureTable_ = nullptr;
  QThread* exportThread_ = nullptr;
  FeExportWorker* exportWorker_ = nullptr;
  QElapsedTimer exportClock_;
  FeExportStats feStats_;
  QRadioButton* feShell_ = nullptr;
  QRadioButton* feSolid_ = nullptr;
  QSpinBox* feLayers_ = nullptr;
  QDoubleSpinBox* feWall_ = nullptr;
  QDoubleSpinBox* feLeaflet_ = nullptr;
  std::array<QPushButton*, 3> feButtons_{};  // .inp, .feb, .vtu
  QProgressBar* feProgress_ = nullptr;
  QLabel* feStatus_ = nullptr;
  QPointer<QMessageBox> feErrorBox_;  // the last failure's dialog while it is open
};

}  // namespace avm
