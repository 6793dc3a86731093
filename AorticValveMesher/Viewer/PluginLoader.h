// Loads the logic module (libavm_logic.so) at run time and asks its versioned entry point for
// the function table; a module built for another interface version is refused with a message.
#pragma once

#include <avm/avm_plugin.h>

#include <QLibrary>
#include <QString>

#include <memory>

class QMessageBox;
class QWidget;

namespace avm {

class PluginLoader {
 public:
  // The module next to the viewer's build (AVM_LOGIC_MODULE_PATH), or $AVM_LOGIC_MODULE.
  static QString defaultModulePath();
  // Open path, look up AVM_PLUGIN_ENTRY_SYMBOL, call it with AVM_PLUGIN_INTERFACE_VERSION.
  // False (and error()) when the file does not load, has no entry point, or refuses the version.
  bool load(const QString& path);
  const AvmPluginApi* api() const { return api_; }
  QString error() const { return error_; }
  QString path() const { return path_; }

 private:
  std::unique_ptr<QLibrary> library_;
  const AvmPluginApi* api_ = nullptr;
  QString error_;
  QString path_;
};

// Show why a module was refused: stderr always, and a (non-blocking) error dialog over parent
// when widgets are available; returns the dialog (the caller may exec() it).
QMessageBox* reportModuleError(QWidget* parent, const QString& message);

}  // namespace avm
