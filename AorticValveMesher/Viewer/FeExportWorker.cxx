#include "FeExportWorker.h"

#include <QElapsedTimer>
#include <QFile>
#include <QFileInfo>

namespace avm {

bool FeExportRequest::formatFor(const QString& path, Format* format) {
  const QString ext = QFileInfo(path).suffix().toLower();
  if (ext == "inp")
    *format = Inp;
  else if (ext == "feb")
    *format = Feb;
  else if (ext == "vtu")
    *format = Vtu;
  else
    return false;
  return true;
}

FeExportWorker::FeExportWorker(const AvmPluginApi* api, AvmQuadMesh* mesh, FeExportRequest request)
    : api_(api), mesh_(mesh), request_(std::move(request)) {}

FeExportWorker::~FeExportWorker() { api_->quadmesh_destroy(mesh_); }

void FeExportWorker::run() {
  // No lower thread priority (unlike the fit's solver): the GUI thread is nearly idle during an
  // export (a busy bar), and a nicer worker made the export 3-20x slower beside other jobs
  // while the event loop's longest gap did not shrink (measured with test_viewer_export).
  // A context of its own: the GUI's context is not used from two threads.
  AvmContext* ctx = api_->context_create();
  QElapsedTimer clock;
  clock.start();
  AvmFeMesh* fe = nullptr;
  AvmStatus st = ctx ? api_->fe_mesh_build(ctx, mesh_, &request_.options, &fe) : AVM_ERR_NO_MEMORY;
  result_.buildMs = clock.nsecsElapsed() / 1e6;
  if (st == AVM_OK) {
    clock.restart();
    const QByteArray p = QFile::encodeName(request_.path);
    switch (request_.format) {
      case FeExportRequest::Inp: st = api_->fe_write_inp(ctx, fe, &request_.options, p.constData()); break;
      case FeExportRequest::Feb: st = api_->fe_write_feb(ctx, fe, &request_.options, p.constData()); break;
      case FeExportRequest::Vtu: st = api_->fe_write_vtu(ctx, fe, p.constData()); break;
    }
    result_.writeMs = clock.nsecsElapsed() / 1e6;
  }
  api_->fe_mesh_destroy(fe);
  result_.status = static_cast<int>(st);
  if (st != AVM_OK) result_.message = ctx ? QString::fromUtf8(api_->context_message(ctx)) : "out of memory";
  api_->context_destroy(ctx);
  emit finished();
}

}  // namespace avm
