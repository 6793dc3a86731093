// The plugin boundary: the real module loads; a module built for interface 999 and a file that
// is no module are refused with a clear message (dialog + stderr), and avm-viewer exits cleanly.
#include "GuiTestUtil.h"

#include <QApplication>
#include <QLibrary>
#include <QMessageBox>
#include <QProcess>
#include <QTemporaryDir>
#include <QtTest>

class TestPluginLoader : public QObject {
  Q_OBJECT
 private slots:
  void realModuleLoads() {
    avm::PluginLoader l;
    QVERIFY2(l.load(avm::PluginLoader::defaultModulePath()), qPrintable(l.error()));
    QCOMPARE(l.api()->interface_version, AVM_PLUGIN_INTERFACE_VERSION);
    QVERIFY(l.api()->fit_run != nullptr);
    QCOMPARE(l.api()->struct_size, static_cast<uint32_t>(sizeof(AvmPluginApi)));
    // interface 2: inference and measurements are in the table
    QVERIFY(l.api()->infer_model_load && l.api()->infer_localise && l.api()->infer_run);
    QVERIFY(l.api()->measure_valve && l.api()->measure_format_table && l.api()->measure_write_json);
  }
  void realModuleRefusesOlderHost() {
    // a host built against an older interface (1: before inference joined the table; 2: before
    // the fit's grading term changed AvmFitParams) gets NULL and a reason naming both versions
    QLibrary lib(avm::PluginLoader::defaultModulePath());
    QVERIFY2(lib.load(), qPrintable(lib.errorString()));
    auto entry = reinterpret_cast<AvmPluginEntryFn>(lib.resolve(AVM_PLUGIN_ENTRY_SYMBOL));
    QVERIFY(entry);
    char reason[256] = "";
    for (unsigned older = 1; older < AVM_PLUGIN_INTERFACE_VERSION; ++older) {
      QVERIFY(entry(older, reason, sizeof reason) == nullptr);
      const QString r = QString::fromUtf8(reason);
      QVERIFY2(r.contains(QString("version %1").arg(AVM_PLUGIN_INTERFACE_VERSION)) &&
                   r.contains(QString("version %1").arg(older)),
               qPrintable(r));
    }
    QVERIFY(entry(AVM_PLUGIN_INTERFACE_VERSION, reason, sizeof reason) != nullptr);
    QCOMPARE(reason[0], '\0');
  }
  void mismatchedModuleRefused() {
    avm::PluginLoader l;
    QVERIFY(!l.load(AVM_FAKE_MODULE_PATH));
    QVERIFY(l.api() == nullptr);
    QVERIFY2(l.error().contains("999") && l.error().contains("refused"), qPrintable(l.error()));
    QMessageBox* box = avm::reportModuleError(nullptr, l.error());
    QVERIFY(box->isVisible());
    QVERIFY(box->text().contains("999"));
    box->close();
  }
  void notAModuleRefused() {
    QTemporaryDir d;
    QFile f(d.filePath("libnot_a_module.so"));
    QVERIFY(f.open(QIODevice::WriteOnly));
    f.write("this is not an ELF file");
    f.close();
    avm::PluginLoader l;
    QVERIFY(!l.load(f.fileName()));
    QVERIFY(l.error().contains("cannot load"));
  }
  void viewerRefusesMismatchedModule() {
    QProcess p;
    p.start(AVM_VIEWER_PATH, {"--batch", "--module", AVM_FAKE_MODULE_PATH});
    QVERIFY(p.waitForFinished(30000));
    QCOMPARE(p.exitStatus(), QProcess::NormalExit);  // no crash
    QCOMPARE(p.exitCode(), 2);
    const QString err = QString::fromLocal8Bit(p.readAllStandardError());
    QVERIFY2(err.contains("refused") && err.contains("999"), qPrintable(err));
  }
};

int main(int argc, char** argv) {
  QApplication app(argc, argv);
  TestPluginLoader t;
  return QTest::qExec(&t, argc, argv);
}

#include "test_plugin_loader.moc"
