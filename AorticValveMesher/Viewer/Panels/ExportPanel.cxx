// The Export panel. The current mesh (fitted, predicted or opened) as .vtp, as an FE mesh
// (Abaqus .inp, FEBio .feb, VTK .vtu; shell S4 or solid C3D8R with a layer count and wall /
// leaflet thickness, avm_fe.h; built and written in a worker thread, FeExportWorker.h), its
// clinical measurements (avm_measure.h) in a table and as JSON, and a screenshot of the window.
#include "ExportPanel.h"

#include "SliceView.h"

#include <vtkImageData.h>
#include <vtkRenderWindow.h>
#include <vtkWindowToImageFilter.h>

#include <QButtonGroup>
#include <QColor>
#include <QDir>
#include <QDoubleSpinBox>
#include <QFile>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QImage>
#include <QLabel>
#include <QMessageBox>
#include <QPainter>
#include <QPixmap>
#include <QProgressBar>
#include <QPushButton>
#include <QRadioButton>
#include <QSettings>
#include <QSpinBox>
#include <QTableWidget>
#include <QThread>
#include <QVBoxLayout>

#include <cmath>
#include <cstring>
#include <vector>

namespace avm {

// The ranges avm_fe_options_validate accepts (avm_fe.h's named constants); the library
// validates the options again when it builds the mesh.
constexpr int kFeMinLayers = AVM_FE_MIN_LAYERS, kFeMaxLayers = AVM_FE_MAX_LAYERS;
constexpr double kFeMinThickness = AVM_FE_MIN_THICKNESS_MM, kFeMaxThickness = AVM_FE_MAX_THICKNESS_MM;

// "solid, 3 layers, wall 1.8 mm, leaflets 0.4 mm" (status texts).
static QString describeFe(const AvmFeOptions& o) {
  QString s = o.solid ? QString("solid, %1 layer%2").arg(o.layers).arg(o.layers == 1 ? "" : "s") : QString("shell");
  return s + QString(", wall %1 mm, leaflets %2 mm")
                 .arg(o.thickness[AVM_COMPONENT_WALL], 0, 'g', 4)
                 .arg(o.thickness[AVM_COMPONENT_LEAFLET0], 0, 'g', 4);
}

ExportPanel::ExportPanel(ViewerScene* scene, QWidget* parent) : QWidget(parent), scene_(scene), api_(scene->api()) {
  auto* layout = new QVBoxLayout(this);
  auto* mesh = new QPushButton("Save mesh (.vtp)...");
  mesh->setObjectName("exportMesh");
  auto* shell = feShell_ = new QRadioButton("shell (S4)");
  auto* solid = feSolid_ = new QRadioButton("solid (hex C3D8R)");
  shell->setObjectName("feShell");
  solid->setObjectName("feSolid");
  shell->setChecked(true);
  auto* group = new QButtonGroup(this);
  group->addButton(shell);
  group->addButton(solid);
  auto* kinds = new QHBoxLayout;
  kinds->addWidget(new QLabel("FE elements:"));
  kinds->addWidget(shell);
  kinds->addWidget(solid);
  // Thickness and layers: the API's defaults and ranges (the CLI's --thickness / --layers).
  AvmFeOptions def;
  api_->fe_options_default(&def);
  auto thicknessBox = [](const char* name, double value, const QString& tip) {
    auto* b = new QDoubleSpinBox;
    b->setObjectName(name);
    b->setRange(kFeMinThickness, kFeMaxThickness);
    b->setDecimals(2);
    b->setSingleStep(0.1);
    b->setSuffix(" mm");
    b->setValue(value);
    b->setToolTip(tip);
    return b;
  };
  feWall_ = thicknessBox("feWallThickness", def.thickness[AVM_COMPONENT_WALL],
                         QString("Aortic wall thickness in mm (%1-%2 mm, default %3 mm). The wall grows outwards "
                                 "from the lumen surface: shell section thickness, or the height of the solid's layers.")
                             .arg(kFeMinThickness)
                             .arg(kFeMaxThickness)
                             .arg(def.thickness[AVM_COMPONENT_WALL]));
  feLeaflet_ = thicknessBox("feLeafletThickness", def.thickness[AVM_COMPONENT_LEAFLET0],
                            QString("Thickness of the three leaflets in mm (%1-%2 mm, default %3 mm). Leaflets are "
                                    "mid-surfaces: shells and solids are centred on them.")
                                .arg(kFeMinThickness)
                                .arg(kFeMaxThickness)
                                .arg(def.thickness[AVM_COMPONENT_LEAFLET0]));
  feLayers_ = new QSpinBox;
  feLayers_->setObjectName("feLayers");
  feLayers_->setRange(kFeMinLayers, kFeMaxLayers);
  feLayers_->setValue(def.layers);
  feLayers_->setToolTip(QString("Hexahedra through the thickness of a solid mesh (%1-%2, default %3); each layer is "
                                "1/layers of the thickness (mm) above. Shells have one element through the thickness.")
                            .arg(kFeMinLayers)
                            .arg(kFeMaxLayers)
                            .arg(def.layers));
  feLayers_->setEnabled(false);  // shells are the default
  connect(solid, &QRadioButton::toggled, this, [this](bool on) { feLayers_->setEnabled(on && !exportThread_); });
  restoreFeSettings();
  auto save = [this] { saveFeSettings(); };
  connect(feWall_, QOverload<double>::of(&QDoubleSpinBox::valueChanged), this, save);
  connect(feLeaflet_, QOverload<double>::of(&QDoubleSpinBox::valueChanged), this, save);
  connect(feLayers_, QOverload<int>::of(&QSpinBox::valueChanged), this, save);
  connect(solid, &QRadioButton::toggled, this, save);
  auto* feForm = new QFormLayout;
  feForm->addRow("Wall thickness:", feWall_);
  feForm->addRow("Leaflet thickness:", feLeaflet_);
  feForm->addRow("Solid layers:", feLayers_);
  auto* feRow = new QHBoxLayout;
  auto* inp = new QPushButton("Abaqus .inp");
  auto* feb = new QPushButton("FEBio .feb");
  auto* vtu = new QPushButton("VTK .vtu");
  inp->setObjectName("exportInp");
  feb->setObjectName("exportFeb");
  vtu->setObjectName("exportVtu");
  feButtons_ = {{inp, feb, vtu}};
  for (QPushButton* b : {inp, feb, vtu}) feRow->addWidget(b);
  feProgress_ = new QProgressBar;
  feProgress_->setObjectName("feExportProgress");
  feProgress_->setRange(0, 1);
  feProgress_->setValue(0);
  feProgress_->setTextVisible(false);
  feProgress_->setMaximumHeight(12);
  feStatus_ = new QLabel("");
  feStatus_->setObjectName("feExportStatus");
  feStatus_->setWordWrap(true);
  auto* measure = new QPushButton("Measure");
  measure->setObjectName("measure");
  auto* saveMeasures = new QPushButton("Save measurements (.json)...");
  saveMeasures->setObjectName("exportMeasurements");
  auto* shot = new QPushButton("Screenshot (.png)...");
  shot->setObjectName("screenshot");
  layout->addWidget(mesh);
  layout->addLayout(kinds);
  layout->addLayout(feForm);
  layout->addLayout(feRow);
  layout->addWidget(feProgress_);
  layout->addWidget(feStatus_);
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
  connect(scene_, &ViewerScene::currentMeshChanged, this, [this](const QString& source) {
    if (source != "fit") measureMesh();  // a fit's measures come from its worker (showMeasures)
  });
}

ExportPanel::~ExportPanel() {
  if (exportThread_) {  // the FE API has no cancel: let the export end (its result is dropped)
    exportThread_->quit();
    exportThread_->wait();
    delete exportWorker_;
  }
}

AvmFeOptions ExportPanel::feOptions() const {
  AvmFeOptions o;
  api_->fe_options_default(&o);
  o.solid = feSolid_->isChecked() ? 1 : 0;
  o.layers = feLayers_->value();
  o.thickness[AVM_COMPONENT_WALL] = feWall_->value();
  for (int k = AVM_COMPONENT_LEAFLET0; k < AVM_COMPONENT_COUNT; ++k) o.thickness[k] = feLeaflet_->value();
  return o;
}

void ExportPanel::setFeControlsEnabled(bool enabled) {
  for (QPushButton* b : feButtons_) b->setEnabled(enabled);
  for (QWidget* c : std::initializer_list<QWidget*>{feShell_, feSolid_, feWall_, feLeaflet_}) c->setEnabled(enabled);
  feLayers_->setEnabled(enabled && feSolid_->isChecked());
}

bool ExportPanel::exportFe(const QString& path, bool solid) {
  if (exportThread_) {
    scene_->fail("an FE export is already running (" + feStats_.path + ")");
    return false;
  }
  if (!scene_->currentMesh()) {
    scene_->fail("no mesh to export yet (fit or run inference first)");
    return false;
  }
  FeExportRequest request;
  request.path = path;
  if (!FeExportRequest::formatFor(path, &request.format)) {
    scene_->fail(path + ": FE export writes .inp, .feb or .vtu");
    return false;
  }
  request.options = feOptions();
  request.options.solid = solid ? 1 : 0;
  // The worker's own copy: a fit or an inference may replace the current mesh meanwhile.
  AvmQuadMesh* copy = api_->quadmesh_clone(scene_->context(), scene_->currentMesh());
  if (!copy) {
    scene_->fail(QString::fromUtf8(api_->context_message(scene_->context())));
    return false;
  }
  feStats_ = FeExportStats();
  feStats_.path = path;
  feStats_.options = request.options;
  exportClock_.start();
  exportWorker_ = new FeExportWorker(api_, copy, std::move(request));
  exportThread_ = new QThread(this);
  exportWorker_->moveToThread(exportThread_);
  connect(exportThread_, &QThread::started, exportWorker_, &FeExportWorker::run);
  connect(exportWorker_, &FeExportWorker::finished, this, &ExportPanel::onFeExportFinished, Qt::QueuedConnection);
  setFeControlsEnabled(false);
  feProgress_->setRange(0, 0);  // busy: the FE API reports no progress
  feStatus_->setText(QString("Exporting %1 (%2)...").arg(QFileInfo(path).fileName(), describeFe(feStats_.options)));
  scene_->status("Exporting " + path + "...");
  exportThread_->start();
  return true;
}

// The FE export choices are remembered between sessions in the viewer's settings
// (QSettings "AorticValveMesher" / "avm-viewer": ~/.config/AorticValveMesher/avm-viewer.conf on
// Linux, or under $XDG_CONFIG_HOME). A value that is missing or not a number keeps the API's
// default; the spin boxes clamp one out of range.
static const char* const kFeSettingWall = "export/wall_thickness_mm";
static const char* const kFeSettingLeaflet = "export/leaflet_thickness_mm";
static const char* const kFeSettingLayers = "export/solid_layers";
static const char* const kFeSettingSolid = "export/solid";

void ExportPanel::restoreFeSettings() {
  QSettings settings("AorticValveMesher", "avm-viewer");
  bool ok = false;
  double v = settings.value(kFeSettingWall).toDouble(&ok);
  if (ok) feWall_->setValue(v);
  v = settings.value(kFeSettingLeaflet).toDouble(&ok);
  if (ok) feLeaflet_->setValue(v);
  const int layers = settings.value(kFeSettingLayers).toInt(&ok);
  if (ok) feLayers_->setValue(layers);
  if (settings.contains(kFeSettingSolid)) feSolid_->setChecked(settings.value(kFeSettingSolid).toBool());
}

void ExportPanel::saveFeSettings() {
  QSettings settings("AorticValveMesher", "avm-viewer");
  settings.setValue(kFeSettingWall, feWall_->value());
  settings.setValue(kFeSettingLeaflet, feLeaflet_->value());
  settings.setValue(kFeSettingLayers, feLayers_->value());
  settings.setValue(kFeSettingSolid, feSolid_->isChecked());
}

void ExportPanel::onFeExportFinished() {
  if (!exportWorker_) return;
  const FeExportResult r = exportWorker_->result();
  exportThread_->quit();
  exportThread_->wait();
  delete exportWorker_;
  exportWorker_ = nullptr;
  exportThread_->deleteLater();
  exportThread_ = nullptr;
  feStats_.status = r.status;
  feStats_.buildMs = r.buildMs;
  feStats_.writeMs = r.writeMs;
  feStats_.seconds = exportClock_.nsecsElapsed() / 1e9;
  setFeControlsEnabled(true);
  feProgress_->setRange(0, 1);
  const QString path = feStats_.path;
  if (r.status == AVM_OK) {
    feProgress_->setValue(1);
    feStatus_->setText(QString("Exported %1 (%2) in %3 s.")
                           .arg(QFileInfo(path).fileName(), describeFe(feStats_.options))
                           .arg(feStats_.seconds, 0, 'f', 1));
    scene_->status("Exported " + path);
  } else {
    feProgress_->setValue(0);
    feStats_.message = QString("FE export to %1 failed: %2").arg(path, r.message);
    feStatus_->setText(feStats_.message);
    scene_->fail(feStats_.message);
    // Non-modal: scripted runs (--batch) and tests are not blocked; one box, the newest fault.
    if (!feErrorBox_) {
      feErrorBox_ = new QMessageBox(QMessageBox::Warning, "FE export failed", "", QMessageBox::Ok, scene_->window());
      feErrorBox_->setObjectName("feExportError");
      feErrorBox_->setAttribute(Qt::WA_DeleteOnClose);
      feErrorBox_->setWindowModality(Qt::NonModal);
    }
    feErrorBox_->setText(feStats_.message);
    feErrorBox_->show();
    feErrorBox_->raise();
  }
  emit feExportFinished(r.status, path);
}

bool ExportPanel::measureMesh() {
  measureTable_->setRowCount(0);
  if (!scene_->currentMesh()) {
    scene_->fail("no mesh to measure yet (fit or run inference first)");
    return false;
  }
  AvmValveMeasures m;
  const AvmStatus st = api_->measure_valve(scene_->context(), scene_->currentMesh(), 0.0, &m);
  return showMeasures(st, m, st == AVM_OK ? QString() : QString::fromUtf8(api_->context_message(scene_->context())));
}

bool ExportPanel::showMeasures(int status, const AvmValveMeasures& m, const QString& why) {
  measureTable_->setRowCount(0);
  if (status != AVM_OK) {
    // a rough mesh (e.g. a poor prediction) can be unmeasurable: say why in the table
    measureTable_->setRowCount(1);
    measureTable_->setItem(0, 0, new QTableWidgetItem("not measurable"));
    measureTable_->setItem(0, 1, new QTableWidgetItem(why));
    scene_->setLastError(why);
    scene_->status("Measurements: " + why);
    return false;
  }
  // A group the mesh cannot give (avm_measure.h: NaN values, the reason in not_measurable)
  // shows its reason in place of the numbers; -1: always measured.
  struct Row {
    QString name;
    std::vector<double> v;
    int group;
  };
  const std::vector<Row> rows = {
      {"annulus diameter min / max", {m.annulus_min_diameter, m.annulus_max_diameter}, AVM_MEASURE_ANNULUS},
      {"annulus diameter (area / perimeter)", {m.annulus_area_diameter, m.annulus_perimeter_diameter}, AVM_MEASURE_ANNULUS},
      {"annulus area (mm^2)", {m.annulus_area}, AVM_MEASURE_ANNULUS},
      {"sinus diameter (mean)", {m.sinus_diameter}, AVM_MEASURE_SINUS},
      {"sinus diameter 0 / 1 / 2", {m.sinus_diameters[0], m.sinus_diameters[1], m.sinus_diameters[2]}, AVM_MEASURE_SINUS},
      {"STJ diameter", {m.stj_diameter}, AVM_MEASURE_STJ},
      {"commissure height C01 / C12 / C20", {m.commissure_height[0], m.commissure_height[1], m.commissure_height[2]}, -1},
      {"intercommissural distance", {m.intercommissural_distance[0], m.intercommissural_distance[1], m.intercommissural_distance[2]}, -1},
      {"geometric height L0 / L1 / L2", {m.geometric_height[0], m.geometric_height[1], m.geometric_height[2]}, -1},
      {"free-edge length L0 / L1 / L2", {m.free_edge_length[0], m.free_edge_length[1], m.free_edge_length[2]}, -1},
      {"effective height L0 / L1 / L2", {m.effective_height[0], m.effective_height[1], m.effective_height[2]}, -1},
      {"coaptation height L0 / L1 / L2", {m.coaptation_height[0], m.coaptation_height[1], m.coaptation_height[2]}, AVM_MEASURE_COAPTATION},
  };
  measureTable_->setRowCount(static_cast<int>(rows.size()) + 2);
  QStringList reasons;
  for (size_t r = 0; r < rows.size(); ++r) {
    const int row = static_cast<int>(r);
    measureTable_->setItem(row, 0, new QTableWidgetItem(rows[r].name));
    const int g = rows[r].group;
    const char* reason = g >= 0 ? m.not_measurable[g] : "";
    if (reason[0]) {
      auto* item = new QTableWidgetItem(QString("not measurable here, because %1").arg(QString::fromUtf8(reason)));
      item->setToolTip(item->text());
      item->setForeground(QColor(170, 60, 0));
      measureTable_->setItem(row, 1, item);
      measureTable_->setSpan(row, 1, 1, measureTable_->columnCount() - 1);
      const QString line = QString("%1: %2").arg(QString::fromUtf8(api_->measure_item_name(static_cast<AvmMeasureItem>(g))),
                                                 QString::fromUtf8(reason));
      if (!reasons.contains(line)) reasons << line;
      continue;
    }
    measureTable_->setSpan(row, 1, 1, 1);
    for (size_t k = 0; k < rows[r].v.size(); ++k)
      measureTable_->setItem(row, static_cast<int>(k) + 1,
                             new QTableWidgetItem(std::isfinite(rows[r].v[k]) ? QString::number(rows[r].v[k], 'f', 2) : "-"));
  }
  const int last = static_cast<int>(rows.size());
  measureTable_->setItem(last, 0, new QTableWidgetItem("valve (coaptation)"));
  measureTable_->setItem(last, 1, new QTableWidgetItem(m.closed ? "closed" : "open"));
  measureTable_->setItem(last + 1, 0, new QTableWidgetItem("widest axial passage / orifice (mm^2)"));
  measureTable_->setItem(last + 1, 1, new QTableWidgetItem(QString::number(m.orifice_opening, 'f', 2)));
  measureTable_->setItem(last + 1, 2, new QTableWidgetItem(QString::number(m.orifice_area, 'f', 1)));
  if (!reasons.isEmpty()) scene_->status("Measurements: not measurable here: " + reasons.join("; "));
  return true;
}

bool ExportPanel::saveMeasurements(const QString& path) {
  if (!scene_->currentMesh()) {
    scene_->fail("no mesh to measure yet (fit or run inference first)");
    return false;
  }
  AvmValveMeasures m;
  if (api_->measure_valve(scene_->context(), scene_->currentMesh(), 0.0, &m) != AVM_OK ||
      api_->measure_write_json(scene_->context(), &m, QFile::encodeName(path).constData()) != AVM_OK) {
    scene_->fail(QString::fromUtf8(api_->context_message(scene_->context())));
    return false;
  }
  scene_->status("Saved " + path);
  return true;
}

bool ExportPanel::exportMesh(const QString& path) {
  if (!scene_->currentMesh()) {
    scene_->fail("no mesh to save yet (fit or run inference first)");
    return false;
  }
  if (api_->quadmesh_write(scene_->context(), scene_->currentMesh(), QFile::encodeName(path).constData()) != AVM_OK) {
    scene_->fail(QString::fromUtf8(api_->context_message(scene_->context())));
    return false;
  }
  scene_->status("Saved " + path);
  return true;
}

// What a VTK view shows, read back from VTK's own framebuffer after a fresh render (the native
// window's buffer cannot be read back reliably once it has been swapped).
static QImage vtkViewImage(vtkRenderWindow* window) {
  auto grab = vtkSmartPointer<vtkWindowToImageFilter>::New();
  grab->SetInput(window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->ShouldRerenderOn();
  grab->Update();
  vtkImageData* image = grab->GetOutput();
  int dims[3];
  image->GetDimensions(dims);
  if (dims[0] <= 0 || dims[1] <= 0 || image->GetNumberOfScalarComponents() != 3) return QImage();
  QImage out(dims[0], dims[1], QImage::Format_RGB888);
  const auto* rgb = static_cast<const unsigned char*>(image->GetScalarPointer());
  for (int y = 0; y < dims[1]; ++y)  // VTK's rows run bottom-up
    std::memcpy(out.scanLine(dims[1] - 1 - y), rgb + static_cast<size_t>(3 * dims[0]) * static_cast<size_t>(y),
                static_cast<size_t>(3 * dims[0]));
  return out;
}

bool ExportPanel::saveScreenshot(const QString& path) {
  // The VTK views are native OpenGL windows, which QWidget::grab() does not see: paint each
  // view's framebuffer over its place in the grabbed window.
  QWidget* window = scene_->window();
  QPixmap shot = window->grab();
  {
    QPainter painter(&shot);
    std::vector<VtkView*> views = {scene_->view3d()};
    for (SliceView* s : scene_->sliceViews()) views.push_back(s->vtkWidget());
    for (VtkView* v : views)
      if (v->isVisible()) painter.drawImage(QRect(v->mapTo(window, QPoint(0, 0)), v->size()), vtkViewImage(v->renderWindow()));
  }
  const bool ok = shot.save(path, "PNG");
  if (!ok) scene_->fail(path + ": cannot write the screenshot");
  return ok;
}

}  // namespace avm
