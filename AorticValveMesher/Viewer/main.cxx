// avm-viewer: the AorticValveMesher desktop application.
//   avm-viewer [--module libavm_logic.so] [--case DIR] [--annotations DIR] [--autosave DIR] [--batch]
// --batch: no modal dialogs (messages go to stderr), for scripted runs.
#include "MainWindow.h"
#include "Panels/AnnotationPanel.h"
#include "Panels/InputsPanel.h"
#include "PluginLoader.h"

#include <QApplication>
#include <QCommandLineParser>
#include <QMessageBox>
#include <QSurfaceFormat>
#include <QVTKOpenGLNativeWidget.h>
#include <vtkOpenGLRenderWindow.h>

int main(int argc, char** argv) {
  // No multisampling: with software OpenGL (Mesa llvmpipe, Xvfb, remote desktops) 8x MSAA
  // multiplies the cost of every redraw, and the live fit redraws many times a second.
  vtkOpenGLRenderWindow::SetGlobalMaximumNumberOfMultiSamples(0);
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
  QApplication app(argc, argv);
  QApplication::setApplicationName("avm-viewer");
  QApplication::setOrganizationName("AorticValveMesher");
  QCommandLineParser cli;
  cli.setApplicationDescription("AorticValveMesher viewer: annotate, fit live, export");
  cli.addHelpOption();
  QCommandLineOption module("module", "logic module to load", "path", avm::PluginLoader::defaultModulePath());
  QCommandLineOption caseDir("case", "case folder to open", "dir");
  QCommandLineOption annotations("annotations", "annotation folder (.mrk.json) to load", "dir");
  QCommandLineOption autosave("autosave", "autosave folder (default: per case under the app data folder)", "dir");
  QCommandLineOption batch("batch", "no modal dialogs; errors to stderr");
  cli.addOptions({module, caseDir, annotations, autosave, batch});
  cli.process(app);

  avm::PluginLoader loader;
  if (!loader.load(cli.value(module))) {
    QMessageBox* box = avm::reportModuleError(nullptr, loader.error());
    if (!cli.isSet(batch)) box->exec();
    return 2;
  }
  avm::MainWindow window(loader.api(), loader.path());
  if (cli.isSet(autosave)) window.annotation()->setAutosaveDirectory(cli.value(autosave));
  window.show();
  if (cli.isSet(caseDir) && !window.inputs()->openCase(cli.value(caseDir)) && cli.isSet(batch)) return 1;
  if (cli.isSet(annotations)) window.annotation()->loadAnnotations(cli.value(annotations));
  return app.exec();
}
