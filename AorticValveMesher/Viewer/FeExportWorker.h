// Builds and writes an FE mesh (avm_fe.h through the plugin table) in a worker thread: the
// offset of a fitted mesh takes seconds (test_viewer_gui's fitted mesh: 1.7 s for shells, 2.9 s
// for 2-layer solids), which must not freeze the GUI. The worker owns a copy of the mesh, so
// the GUI may replace its current mesh (a fit or an inference finishing) while the export runs.
// The files are written by the logic library, which writes a temporary file next to the target
// and renames it into place (avm_write_file_atomic; the .vtu's VTK writer the same way): a
// failed export leaves no partial file and an existing file untouched. The FE API has no
// progress callback and no cancel, so the GUI shows a busy indicator and the destructor waits
// for the job to end.
#pragma once

#include <avm/avm_plugin.h>

#include <QObject>
#include <QString>

#include <string>

namespace avm {

// One export: where, which writer, which options (solid, layers, thickness...).
struct FeExportRequest {
  enum Format { Inp, Feb, Vtu };
  QString path;  // as the user gave it (messages)
  Format format = Inp;
  AvmFeOptions options{};
  // The writer for a file name's suffix (inp, feb, vtu; case-insensitive); false for others.
  static bool formatFor(const QString& path, Format* format);
};

// What the export did.
struct FeExportResult {
  int status = -1;       // AvmStatus (-1: not run)
  QString message;       // the library's message when status != AVM_OK (names the file)
  double buildMs = 0;    // avm_fe_mesh_build
  double writeMs = 0;    // the writer (format + temporary file + rename)
};

class FeExportWorker : public QObject {
  Q_OBJECT
 public:
  // Takes ownership of mesh (a copy of the current mesh, made by the caller).
  FeExportWorker(const AvmPluginApi* api, AvmQuadMesh* mesh, FeExportRequest request);
  ~FeExportWorker() override;
  const FeExportRequest& request() const { return request_; }
  // Valid after finished().
  const FeExportResult& result() const { return result_; }

 public slots:
  void run();

 signals:
  void finished();

 private:
  const AvmPluginApi* api_;
  AvmQuadMesh* mesh_;
  FeExportRequest request_;
  FeExportResult result_;
};

}  // namespace avm
