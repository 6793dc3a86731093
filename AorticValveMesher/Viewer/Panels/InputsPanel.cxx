#include "InputsPanel.h"

#include "AvmVtkConvert.h"
#include "LiveFitView.h"
#include "SliceView.h"

#include <vtkImageData.h>
#include <vtkMatrix4x4.h>

#include <QDir>
#include <QFile>
#include <QFileDialog>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QThread>
#include <QSpinBox>
#include <QVBoxLayout>

namespace avm {

InputsPanel::InputsPanel(ViewerScene* scene, QWidget* parent) : QWidget(parent), scene_(scene), api_(scene->api()) {
  auto* layout = new QVBoxLayout(this);
  auto* openCaseBtn = new QPushButton("Open case folder...");
  auto* openCtBtn = new QPushButton("Open CT...");
  auto* openSurfBtn = new QPushButton("Open surface (wall, leaflet0..2)...");
  auto* openTplBtn = new QPushButton("Open template...");
  auto* openMeshBtn = new QPushButton("Open mesh (fitted / predicted)...");
  connect(openCaseBtn, &QPushButton::clicked, this, [this] {
    const QString d = QFileDialog::getExistingDirectory(this, "Case folder");
    if (!d.isEmpty()) openCase(d);
  });
  connect(openCtBtn, &QPushButton::clicked, this, [this] {
    const QString f = QFileDialog::getOpenFileName(this, "CT volume", QString(), "Volumes (*.nii *.nii.gz *.nrrd *.nhdr *.mha *.mhd)");
    if (!f.isEmpty()) openCt(f);
  });
  connect(openSurfBtn, &QPushButton::clicked, this, [this] {
    const QStringList files = QFileDialog::getOpenFileNames(this, "Surfaces named wall.*, leaflet0.*, ...", QString(),
                                                            "Surfaces (*.vtp *.vtk *.stl *.obj *.ply)");
    for (const QString& f : files)
      for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
        if (QFileInfo(f).baseName() == (c == 0 ? QString("wall") : QString("leaflet%1").arg(c - 1))) openSurface(c, f);
  });
  connect(openTplBtn, &QPushButton::clicked, this, [this] {
    const QString f = QFileDialog::getOpenFileName(this, "Quad template", QString(), "Meshes (*.vtp *.vtk *.vtu)");
    if (!f.isEmpty()) openTemplate(f);
  });
  connect(openMeshBtn, &QPushButton::clicked, this, [this] {
    const QString f = QFileDialog::getOpenFileName(this, "Quad mesh (template layout)", QString(), "Meshes (*.vtp *.vtk *.vtu)");
    if (!f.isEmpty()) openMesh(f);
  });
  auto* openSegBtn = new QPushButton("Open segmentation (label map, .seg.nrrd)...");
  openSegBtn->setObjectName("openSegmentation");
  connect(openSegBtn, &QPushButton::clicked, this, [this] {
    const QString f = QFileDialog::getOpenFileName(this, "Segmentation", QString(),
                                                   "Segmentations (*.seg.nrrd *.nii *.nii.gz *.nrrd *.nhdr *.mha *.mhd)");
    if (!f.isEmpty()) openSegmentation(f, segMap_->text());
  });
  for (QPushButton* b : {openCaseBtn, openCtBtn, openSurfBtn, openTplBtn, openMeshBtn, openSegBtn}) layout->addWidget(b);
  auto* segRow = new QHBoxLayout;
  segMap_ = new QLineEdit;
  segMap_->setObjectName("segmentationMap");
  segMap_->setPlaceholderText("wall=1,leaflet0=2,leaflet1=3,leaflet2=4");
  segMap_->setToolTip("Which label (label maps) or segment name (.seg.nrrd) each structure is, as avm surfaces --map "
                      "takes it; empty: labels 1-4, segments matched by their names.");
  segRow->addWidget(new QLabel("Map"));
  segRow->addWidget(segMap_, 1);
  layout->addLayout(segRow);
  auto* segProgressRow = new QHBoxLayout;
  segProgress_ = new QProgressBar;
  segProgress_->setObjectName("segmentationProgress");
  segProgress_->setRange(0, 1000);
  segProgress_->setValue(0);
  segProgress_->setFormat("");
  segProgress_->setTextVisible(true);
  segCancel_ = new QPushButton("Cancel");
  segCancel_->setObjectName("cancelSegmentation");
  segCancel_->setEnabled(false);
  connect(segCancel_, &QPushButton::clicked, this, &InputsPanel::cancelSegmentation);
  segProgressRow->addWidget(segProgress_, 1);
  segProgressRow->addWidget(segCancel_);
  layout->addLayout(segProgressRow);
  segReport_ = new QLabel;
  segReport_->setObjectName("segmentationReport");
  segReport_->setWordWrap(true);
  segReport_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  layout->addWidget(segReport_);
  inputsLabel_ = new QLabel("Nothing loaded.");
  inputsLabel_->setWordWrap(true);
  layout->addWidget(inputsLabel_);
  auto* wl = new QHBoxLayout;
  window_ = new QSpinBox;
  window_->setRange(1, 5000);
  window_->setValue(800);
  level_ = new QSpinBox;
  level_->setRange(-1500, 3000);
  level_->setValue(200);
  wl->addWidget(new QLabel("Window"));
  wl->addWidget(window_);
  wl->addWidget(new QLabel("Level"));
  wl->addWidget(level_);
  layout->addLayout(wl);
  auto applyWl = [this] {
    for (SliceView* s : scene_->sliceViews()) {
      s->setWindowLevel(window_->value(), level_->value());
      s->render();
    }
  };
  connect(window_, QOverload<int>::of(&QSpinBox::valueChanged), this, applyWl);
  connect(level_, QOverload<int>::of(&QSpinBox::valueChanged), this, applyWl);
}

InputsPanel::~InputsPanel() {
  if (segThread_) {  // its result is dropped
    segWorker_->requestCancel();
    segThread_->quit();
    segThread_->wait();
    delete segWorker_;
  }
}

bool InputsPanel::openSurface(int component, const QString& path) {
  AvmSurface* s = nullptr;
  if (api_->surface_read(scene_->context(), QFile::encodeName(path).constData(), &s) != AVM_OK) {
    scene_->fail(QString::fromUtf8(api_->context_message(scene_->context())));
    return false;
  }
  scene_->setSurface(component, s, path);
  return true;
}

bool InputsPanel::openCt(const QString& path) {
  if (scene_->inferenceBusy()) {
    scene_->fail("inference is running on the open CT: wait for it before opening another");
    return false;
  }
  AvmVolume* v = nullptr;
  if (api_->volume_read(scene_->context(), QFile::encodeName(path).constData(), &v) != AVM_OK) {
    scene_->fail(QString::fromUtf8(api_->context_message(scene_->context())));
    return false;
  }
  auto m = vtkSmartPointer<vtkMatrix4x4>::New();
  vtkSmartPointer<vtkImageData> image = volumeToImage(*api_, v, m);
  for (SliceView* s : scene_->sliceViews()) {
    s->setImage(image, m);
    s->setWindowLevel(window_->value(), level_->value());
  }
  scene_->setVolume(v);  // the Inference panel places its ROI box on it
  return true;
}

bool InputsPanel::openTemplate(const QString& path) {
  AvmQuadMesh* m = nullptr;
  if (api_->quadmesh_read(scene_->context(), QFile::encodeName(path).constData(), &m) != AVM_OK) {
    scene_->fail(QString::fromUtf8(api_->context_message(scene_->context())));
    return false;
  }
  scene_->setTemplate(m);
  return true;
}

bool InputsPanel::openMesh(const QString& path) {
  if (scene_->fitBusy() || scene_->inferenceBusy()) {
    scene_->fail("a fit or an inference is running: wait for it before opening a mesh");
    return false;
  }
  AvmQuadMesh* m = nullptr;
  if (api_->quadmesh_read(scene_->context(), QFile::encodeName(path).constData(), &m) != AVM_OK) {
    scene_->fail(QString::fromUtf8(api_->context_message(scene_->context())));
    return false;
  }
  scene_->setCurrentMesh(m, "file");
  scene_->status("Opened mesh " + path);
  return true;
}

bool InputsPanel::openCase(const QString& dir) {
  QDir d(dir);
  if (!d.exists()) {
    scene_->fail(dir + ": no such folder");
    return false;
  }
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const QString name = c == 0 ? "wall" : QString("leaflet%1").arg(c - 1);
    if (!openSurface(c, d.filePath(name + ".vtp"))) return false;
  }
  if (QFile::exists(d.filePath("ct.nii.gz")) && !openCt(d.filePath("ct.nii.gz"))) return false;
  if (!scene_->templateMesh() &&
      !openTemplate(QString::fromUtf8(AVM_RESOURCES_DIR) + "/Templates/avm_template_default.vtp"))
    return false;
  finishCaseOpen(d.absolutePath(), "4 surfaces");
  return true;
}

void InputsPanel::finishCaseOpen(const QString& dir, const QString& what) {
  scene_->setCaseDir(dir);
  scene_->fitView()->setVisible(false);
  scene_->resetCamera3d();
  scene_->emitCaseOpened(scene_->caseDir());  // the Annotation panel restores the case's autosave
  inputsLabel_->setText(QString("Case %1: %2%3, template %4 nodes")
                            .arg(scene_->caseDir(), what, scene_->volume() ? ", CT" : "")
                            .arg(api_->quadmesh_point_count(scene_->templateMesh())));
  scene_->status("Loaded " + scene_->caseDir());
  scene_->renderAll();
}

bool InputsPanel::openSegmentation(const QString& path, const QString& mapText, const QString& outDir) {
  if (segThread_) {
    scene_->fail("surfaces are already being extracted from " + segResult_.message);
    return false;
  }
  if (scene_->fitBusy()) {
    scene_->fail("a fit is running on the current surfaces: wait for it before opening a segmentation");
    return false;
  }
  const QFileInfo info(path);
  if (!info.isFile()) {
    scene_->fail(path + ": no such file");
    return false;
  }
  SegmentationRequest request;
  request.path = path;
  request.outDir = !outDir.isEmpty() ? outDir : info.absoluteDir().filePath(info.baseName() + "_surfaces");
  api_->seg_map_default(&request.map);
  if (!mapText.trimmed().isEmpty() &&
      api_->seg_map_parse(scene_->context(), mapText.trimmed().toUtf8().constData(), &request.map) != AVM_OK) {
    scene_->fail(QString("%1: map: %2").arg(path, QString::fromUtf8(api_->context_message(scene_->context()))));
    return false;
  }
  // The wall's ends: the rim curves beside the file (wall_inflow / wall_outflow.mrk.json, as
  // `avm surfaces --cut-curves` takes them), else the rims drawn in the Annotation panel, else
  // where the labelled root ends.
  std::array<std::vector<double>, 2> rims;
  const QString rimNames[2] = {"wall_inflow.mrk.json", "wall_outflow.mrk.json"};
  bool besideFile = true;
  for (int k = 0; k < 2; ++k) {
    AvmPolyline* line = nullptr;
    const QString f = info.absoluteDir().filePath(rimNames[k]);
    if (!QFile::exists(f) ||
        api_->markups_read_curve(scene_->context(), QFile::encodeName(f).constData(), &line) != AVM_OK) {
      besideFile = false;
      break;
    }
    const double* x = api_->polyline_points(line);
    rims[static_cast<size_t>(k)].assign(x, x + 3 * api_->polyline_point_count(line));
    api_->polyline_destroy(line);
  }
  if (besideFile && cutPlanesFromRims(api_, rims[0], rims[1], &request.planes)) {
    request.nPlanes = 2;
    request.planesFrom = "the rim curves beside the file";
  } else {
    for (int k = 0; k < 2; ++k) rims[static_cast<size_t>(k)].clear();
    for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
      const QString name = QString::fromUtf8(api_->fit_curve_name(i));
      const int k = name == "wall_inflow" ? 0 : (name == "wall_outflow" ? 1 : -1);
      if (k < 0 || !scene_->model()->curveDone(i)) continue;
      for (const Point3& p : scene_->model()->curve(i).path) rims[static_cast<size_t>(k)].insert(rims[static_cast<size_t>(k)].end(), p.begin(), p.end());
    }
    if (cutPlanesFromRims(api_, rims[0], rims[1], &request.planes)) {
      request.nPlanes = 2;
      request.planesFrom = "the rims drawn in the Annotation panel";
    } else {
      request.planesFrom = "where the labelled root ends";
    }
  }
  segResult_ = SegmentationResult();
  segResult_.message = path;  // while it runs: what is being read
  segPlanesFrom_ = request.planesFrom;
  segWorker_ = new SegmentationWorker(api_, std::move(request));
  segThread_ = new QThread(this);
  segWorker_->moveToThread(segThread_);
  connect(segThread_, &QThread::started, segWorker_, &SegmentationWorker::run);
  connect(segWorker_, &SegmentationWorker::progressed, this, [this] {
    if (!segWorker_) return;
    segProgress_->setValue(static_cast<int>(1000.0 * segWorker_->fraction()));
    segProgress_->setFormat(segWorker_->stage());
  }, Qt::QueuedConnection);
  connect(segWorker_, &SegmentationWorker::finished, this, &InputsPanel::onSegmentationFinished, Qt::QueuedConnection);
  segProgress_->setValue(0);
  segProgress_->setFormat("reading " + info.fileName());
  segCancel_->setEnabled(true);
  segReport_->setText(QString("Extracting the surfaces of %1...").arg(info.fileName()));
  scene_->setSurfacesBusy(true);
  scene_->status("Extracting surfaces from " + path + "...");
  segThread_->start();
  return true;
}

void InputsPanel::cancelSegmentation() {
  if (!segWorker_) return;
  segWorker_->requestCancel();
  segProgress_->setFormat("cancelling...");
}

void InputsPanel::onSegmentationFinished() {
  if (!segWorker_) return;
  segResult_ = segWorker_->takeResult();
  segThread_->quit();
  segThread_->wait();
  delete segWorker_;
  segWorker_ = nullptr;
  segThread_->deleteLater();
  segThread_ = nullptr;
  segCancel_->setEnabled(false);
  scene_->setSurfacesBusy(false);
  if (segResult_.status != AVM_OK) {
    segProgress_->setValue(0);
    segProgress_->setFormat(segResult_.status == AVM_ERR_CANCELLED ? "cancelled" : "failed");
    segReport_->setText(segResult_.message);
    scene_->fail(segResult_.message);
    emit segmentationFinished(segResult_.status);
    return;
  }
  segProgress_->setValue(1000);
  segProgress_->setFormat(QString("done in %1 s").arg(segResult_.report.seconds, 0, 'f', 1));
  for (int c = 0; c < AVM_SEG_STRUCTURE_COUNT; ++c) {
    const size_t k = static_cast<size_t>(c);
    scene_->setSurface(c, segResult_.surfaces[k], segResult_.paths[k]);  // the scene owns them now
    segResult_.surfaces[k] = nullptr;
  }
  segReport_->setText(segmentationReportText());
  if (!scene_->templateMesh() &&
      !openTemplate(QString::fromUtf8(AVM_RESOURCES_DIR) + "/Templates/avm_template_default.vtp")) {
    emit segmentationFinished(AVM_ERR_IO);
    return;
  }
  finishCaseOpen(QFileInfo(segResult_.paths[0]).absolutePath(), "4 surfaces from a segmentation");
  emit segmentationFinished(AVM_OK);
}

QString InputsPanel::segmentationReportText() const {
  if (segResult_.status != AVM_OK) return segResult_.message;
  const AvmSurfacesReport& r = segResult_.report;
  QString text = QString("Surfaces from a segmentation, written to %1 (%2 s):")
                     .arg(QFileInfo(segResult_.paths[0]).absolutePath())
                     .arg(r.seconds, 0, 'f', 1);
  for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s) {
    const AvmSurfaceReport& q = r.structure[s];
    text += QString("\n%1 (%2): %3 voxels; %4 islands removed (%5 voxels), %6 voxels filled, %7 surface holes filled, "
                    "%8 pieces removed; %9 triangles, %10 open boundaries")
                .arg(QString::fromUtf8(api_->seg_structure_name(s)), segResult_.sources[static_cast<size_t>(s)])
                .arg(q.voxels)
                .arg(q.islands_removed)
                .arg(q.island_voxels)
                .arg(q.voxels_filled)
                .arg(q.surface_holes_filled)
                .arg(q.pieces_removed)
                .arg(q.triangles)
                .arg(q.boundary_loops);
    if (s > 0) text += QString("; slab %1 mm thick, %2 % paired").arg(q.thickness_mm, 0, 'f', 2).arg(100.0 * q.paired_fraction, 0, 'f', 0);
  }
  text += QString("\nwall cut at %1").arg(segPlanesFrom_);
  return text;
}

}  // namespace avm
