// The plugin boundary: the real module loads; a module built for interface 999 and a file that
// is no module are refused with a clear message (dialog + stderr), and avm-viewer exits cleanly.
#include "GuiTestUtil.h"

#include <QApplication>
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
    QVERIFY(l.api()->reserved_inference == nullptr);  // no inference in this module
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
