#include "PluginLoader.h"

#include <QMessageBox>

#include <cstdio>

namespace avm {

QString PluginLoader::defaultModulePath() {
  const QByteArray env = qgetenv("AVM_LOGIC_MODULE");
  if (!env.isEmpty()) return QString::fromLocal8Bit(env);
  return QString::fromUtf8(AVM_LOGIC_MODULE_PATH);
}

bool PluginLoader::load(const QString& path) {
  api_ = nullptr;
  path_ = path;
  library_ = std::make_unique<QLibrary>(path);
  if (!library_->load()) {
    error_ = QString("cannot load the logic module %1: %2").arg(path, library_->errorString());
    return false;
  }
  auto entry = reinterpret_cast<AvmPluginEntryFn>(library_->resolve(AVM_PLUGIN_ENTRY_SYMBOL));
  if (!entry) {
    error_ = QString("%1 is not an AorticValveMesher logic module: no %2 entry point").arg(path, AVM_PLUGIN_ENTRY_SYMBOL);
    library_->unload();
    return false;
  }
  char reason[512] = "";
  const AvmPluginApi* api = entry(AVM_PLUGIN_INTERFACE_VERSION, reason, sizeof reason);
  if (!api) {
    error_ = QString("the logic module %1 was refused: %2").arg(path, reason[0] ? reason : "no reason given");
    library_->unload();
    return false;
  }
  // A module that answers with a table of another version (or size) is refused too.
  if (api->interface_version != AVM_PLUGIN_INTERFACE_VERSION || api->struct_size != sizeof(AvmPluginApi)) {
    error_ = QString("the logic module %1 was refused: it returned interface version %2 (table size %3), "
                     "the viewer needs version %4 (table size %5)")
                 .arg(path)
                 .arg(api->interface_version)
                 .arg(api->struct_size)
                 .arg(AVM_PLUGIN_INTERFACE_VERSION)
                 .arg(static_cast<unsigned>(sizeof(AvmPluginApi)));
    library_->unload();
    return false;
  }
  api_ = api;
  error_.clear();
  return true;
}

QMessageBox* reportModuleError(QWidget* parent, const QString& message) {
  std::fprintf(stderr, "avm-viewer: %s\n", message.toLocal8Bit().constData());
  std::fflush(stderr);
  auto* box = new QMessageBox(QMessageBox::Critical, "AorticValveMesher: logic module refused", message,
                              QMessageBox::Close, parent);
  box->setObjectName("moduleErrorDialog");
  box->setAttribute(Qt::WA_DeleteOnClose);
  box->show();
  return box;
}

}  // namespace avm
