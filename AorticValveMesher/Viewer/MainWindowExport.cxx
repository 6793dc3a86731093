// MainWindow: the Export section. The current mesh (fitted or predicted) as .vtp, as an FE
// mesh (Abaqus .inp, FEBio .feb, VTK .vtu; shell S4R or solid C3D8R, avm_fe.h), its clinical
// measurements (avm_measure.h) in a table and as JSON, and a screenshot of the window.
#include "MainWindow.h"

#include <QButtonGroup>
#include <QDir>
#include <QFileDialog>
#include <QFileInfo>
#include <QHeaderView>
#include <QLabel>
#include <QPushButton>
#include <QRadioButton>
#include <QStatusBar>
#include <QTableWidget>
#include <QVBoxLayout>

namespace avm {

QWidget* MainWindow::buildExportSection() {
  auto* w = new QWidget;
  auto* layout = new QVBoxLayout(w);
  auto* mesh = new QPushButton("Save mesh (.vtp)...");
  mesh->setObjectName("exportMesh");
  auto* shell = new QRadioButton("shell (S4R)");
  auto* solid = new QRadioButton("solid (hex C3D8R)");
  shell->setObjectName("feShell");
  solid->setObjectName("feSolid");
  shell->setChecked(true);
  auto* group = new QButtonGroup(w);
  group->addButton(shell);
  group->addButton(solid);
  auto* kinds = new QHBoxLayout;
  kinds->addWidget(new QLabel("FE elements:"));
  kinds->addWidget(shell);
  kinds->addWidget(solid);
  auto* feRow = new QHBoxLayout;
  auto* inp = new QPushButton("Abaqus .inp");
  auto* feb = new QPushButton("FEBio .feb");
  auto* vtu = new QPushButton("VTK .vtu");
  inp->setObjectName("exportInp");
  feb->setObjectName("exportFeb");
  vtu->setObjectName("exportVtu");
  for (QPushButton* b : {inp, feb, vtu}) feRow->addWidget(b);
  auto* measure = new QPushButton("Measure");
  measure->setObjectName("measure");
  auto* saveMeasures = new QPushButton("Save measurements (.json)...");
  saveMeasures->setObjectName("exportMeasurements");
  auto* shot = new QPushButton("Screenshot (.png)...");
  shot->setObjectName("screenshot");
  layout->addWidget(mesh);
  layout->addLayout(kinds);
  layout->addLayout(feRow);
  auto* mRow = new QHBoxLayout;
  mRow->addWidget(measure);
  mRow->addWidget(saveMeasures, 1);
  layout->addLayout(mRow);
  measureTable_ = new QTableWidget(0, 4);
  measureTable_->setObjectName("measureTable");
  measureTable_->setHorizontalHeaderLabels({"measure (mm)", "", "", ""});
  measureTable_->verticalHeader()->hide();
  measureTable_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  measureTable_->horizontalHeader()->setStretchLastSection(true);
  measureTable_->setMinimumHeight(250);
  layout->addWidget(measureTable_);
  layout->addWidget(shot);

  // A file name: from the dialog, or exportDir_/name when an export directory is set.
  auto target = [this](const QString& title, const QString& name, const QString& filter) {
    if (!exportDir_.isEmpty()) return QDir(exportDir_).filePath(name);
    return QFileDialog::getSaveFileName(this, title, name, filter);
  };
  connect(mesh, &QPushButton::clicked, this, [this, target] {
    const QString f = target("Mesh", "mesh.vtp", "VTK (*.vtp *.vtk *.vtu)");
    if (!f.isEmpty()) exportMesh(f);
  });
  for (QPushButton* b : {inp, feb, vtu}) {
    const QString ext = b == inp ? "inp" : (b == feb ? "feb" : "vtu");
    connect(b, &QPushButton::clicked, this, [this, target, ext, solid] {
      const QString f = target("FE mesh", "valve." + ext, QString("FE (*.%1)").arg(ext));
      if (!f.isEmpty()) exportFe(f, solid->isChecked());
    });
  }
  connect(measure, &QPushButton::clicked, this, [this] { measureMesh(); });
  connect(saveMeasures, &QPushButton::clicked, this, [this, target] {
    const QString f = target("Measurements", "measurements.json", "JSON (*.json)");
    if (!f.isEmpty()) saveMeasurements(f);
  });
  connect(shot, &QPushButton::clicked, this, [this, target] {
    const QString f = target("Screenshot", "screenshot.png", "PNG (*.png)");
    if (!f.isEmpty()) saveScreenshot(f);
  });
  return w;
}

bool MainWindow::measureMesh() {
  measureTable_->setRowCount(0);
  if (!fitted_) {
    fail("no mesh to measure yet (fit or run inference first)");
    return false;
  }
  AvmValveMeasures m;
  const AvmStatus st = api_->measure_valve(ctx_, fitted_, 0.0, &m);
  return showMeasures(st, m, st == AVM_OK ? QString() : QString::fromUtf8(api_->context_message(ctx_)));
}

bool MainWindow::showMeasures(AvmStatus status, const AvmValveMeasures& m, const QString& why) {
  measureTable_->setRowCount(0);
  if (status != AVM_OK) {
    // a rough mesh (e.g. a poor prediction) can be unmeasurable: say why in the table
    measureTable_->setRowCount(1);
    measureTable_->setItem(0, 0, new QTableWidgetItem("not measurable"));
    measureTable_->setItem(0, 1, new QTableWidgetItem(why));
    lastError_ = why;
    statusBar()->showMessage("Measurements: " + why);
    return false;
  }
  struct Row {
    QString name;
    std::vector<double> v;
  };
  const std::vector<Row> rows = {
      {"annulus diameter min / max", {m.annulus_min_diameter, m.annulus_max_diameter}},
      {"annulus diameter (area / perimeter)", {m.annulus_area_diameter, m.annulus_perimeter_diameter}},
      {"annulus area (mm^2)", {m.annulus_area}},
      {"sinus diameter (mean)", {m.sinus_diameter}},
      {"sinus diameter 0 / 1 / 2", {m.sinus_diameters[0], m.sinus_diameters[1], m.sinus_diameters[2]}},
      {"STJ diameter", {m.stj_diameter}},
      {"commissure height C01 / C12 / C20", {m.commissure_height[0], m.commissure_height[1], m.commissure_height[2]}},
      {"intercommissural distance", {m.intercommissural_distance[0], m.intercommissural_distance[1], m.intercommissural_distance[2]}},
      {"geometric height L0 / L1 / L2", {m.geometric_height[0], m.geometric_height[1], m.geometric_height[2]}},
      {"free-edge length L0 / L1 / L2", {m.free_edge_length[0], m.free_edge_length[1], m.free_edge_length[2]}},
      {"effective height L0 / L1 / L2", {m.effective_height[0], m.effective_height[1], m.effective_height[2]}},
      {"coaptation height L0 / L1 / L2", {m.coaptation_height[0], m.coaptation_height[1], m.coaptation_height[2]}},
  };
  measureTable_->setRowCount(static_cast<int>(rows.size()) + 1);
  for (size_t r = 0; r < rows.size(); ++r) {
    measureTable_->setItem(static_cast<int>(r), 0, new QTableWidgetItem(rows[r].name));
    for (size_t k = 0; k < rows[r].v.size(); ++k)
      measureTable_->setItem(static_cast<int>(r), static_cast<int>(k) + 1, new QTableWidgetItem(QString::number(rows[r].v[k], 'f', 2)));
  }
  const int last = static_cast<int>(rows.size());
  measureTable_->setItem(last, 0, new QTableWidgetItem("valve (coaptation)"));
  measureTable_->setItem(last, 1, new QTableWidgetItem(m.closed ? "closed" : "not closed"));
  return true;
}

bool MainWindow::saveMeasurements(const QString& path) {
  if (!fitted_) {
    fail("no mesh to measure yet (fit or run inference first)");
    return false;
  }
  AvmValveMeasures m;
  if (api_->measure_valve(ctx_, fitted_, 0.0, &m) != AVM_OK ||
      api_->measure_write_json(ctx_, &m, QFile::encodeName(path).constData()) != AVM_OK) {
    fail(QString::fromUtf8(api_->context_message(ctx_)));
    return false;
  }
  statusBar()->showMessage("Saved " + path);
  return true;
}

}  // namespace avm
