#include "MainWindow.h"

#include "AvmVtkConvert.h"
#include "CollapsibleSection.h"
#include "CurveAnnotationWidget.h"
#include "LandmarkPlacementWidget.h"
#include "LiveFitView.h"
#include "SliceView.h"

#include <vtkActor.h>
#include <vtkBoxWidget2.h>
#include <vtkCallbackCommand.h>
#include <vtkCamera.h>
#include <vtkCommand.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkImageData.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkMatrix4x4.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>

#include <QAction>
#include <QComboBox>
#include <QDir>
#include <QFileDialog>
#include <QFileInfo>
#include <QGridLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QMenuBar>
#include <QProgressBar>
#include <QPushButton>
#include <QRadioButton>
#include <QScrollArea>
#include <QSpinBox>
#include <QSplitter>
#include <QStandardPaths>
#include <QStatusBar>
#include <vtkQuadricDecimation.h>
#include <QTableWidget>
#include <QVBoxLayout>

#include <cstdio>

namespace avm {

MainWindow::MainWindow(const AvmPluginApi* api, const QString& modulePath, QWidget* parent)
    : QMainWindow(parent), api_(api), ctx_(api->context_create()), model_(new AnnotationModel(api, this)) {
  setWindowTitle("AorticValveMesher");
  view3d_ = new VtkView(this);
  view3d_->setObjectName("view3d");
  auto window = vtkSmartPointer<vtkGenericOpenGLRenderWindow>::New();
  view3d_->setRenderWindow(window);
  renderer3d_ = vtkSmartPointer<vtkRenderer>::New();
  renderer3d_->SetBackground(0.32, 0.34, 0.43);
  renderer3d_->SetBackground2(0.05, 0.05, 0.1);
  renderer3d_->GradientBackgroundOn();
  window->AddRenderer(renderer3d_);
  view3d_->interactor()->SetInteractorStyle(vtkSmartPointer<vtkInteractorStyleTrackballCamera>::New());
  fit_ = std::make_unique<LiveFitView>(renderer3d_);
  // Count completed 3D renders (the live-fit test checks the view was redrawn during a fit).
  auto renderCounter = vtkSmartPointer<vtkCallbackCommand>::New();
  renderCounter->SetClientData(this);
  renderCounter->SetCallback([](vtkObject*, unsigned long, void* self, void*) {
    auto* w = static_cast<MainWindow*>(self);
    if (w->thread_) ++w->stats_.renders3d;
  });
  window->AddObserver(vtkCommand::EndEvent, renderCounter);

  auto* views = new QWidget(this);
  auto* grid = new QGridLayout(views);
  grid->setContentsMargins(0, 0, 0, 0);
  grid->setSpacing(2);
  grid->addWidget(view3d_, 0, 0);
  const SliceView::Axis axes[3] = {SliceView::Sagittal, SliceView::Coronal, SliceView::Axial};
  for (SliceView::Axis a : axes) {
    slices_[static_cast<size_t>(a)] = new SliceView(a, views);
    connect(slices_[static_cast<size_t>(a)], &SliceView::pointClicked, this, [this](double x, double y, double z) {
      landmarks_->placeAt(x, y, z);
    });
  }
  grid->addWidget(slices_[SliceView::Axial], 0, 1);
  grid->addWidget(slices_[SliceView::Coronal], 1, 0);
  grid->addWidget(slices_[SliceView::Sagittal], 1, 1);
  for (int a = 0; a < 3; ++a) {
    const double rgb[3] = {0.9, 0.9, 0.3};
    cutIds_[AVM_COMPONENT_COUNT][static_cast<size_t>(a)] = slices_[static_cast<size_t>(a)]->addCut(fit_->mesh(), rgb, 1.5);
    slices_[static_cast<size_t>(a)]->setCutVisible(cutIds_[AVM_COMPONENT_COUNT][static_cast<size_t>(a)], false);
  }

  curves_ = new CurveAnnotationWidget(model_, this);
  curves_->setScene(renderer3d_, view3d_->interactor());
  landmarks_ = new LandmarkPlacementWidget(model_, this);
  landmarks_->setScene(renderer3d_, view3d_->interactor());
  connect(curves_, &CurveAnnotationWidget::renderRequested, this, [this] { view3d_->renderWindow()->Render(); });
  connect(landmarks_, &LandmarkPlacementWidget::renderRequested, this, [this] { view3d_->renderWindow()->Render(); });

  auto* panel = new QWidget(this);
  auto* panelLayout = new QVBoxLayout(panel);
  auto* title = new QLabel(QString("<b>Aortic Valve Mesher</b><br><small>logic module %1 (interface %2)<br>%3</small>")
                               .arg(api_->module_version)
                               .arg(api_->interface_version)
                               .arg(modulePath),
                           panel);
  title->setWordWrap(true);
  panelLayout->addWidget(title);
  const std::pair<const char*, QWidget*> sections[] = {{"Inputs", buildInputsSection()},
                                                       {"Annotation", buildAnnotationSection()},
                                                       {"Fitting", buildFittingSection()},
                                                       {"Inference", buildInferenceSection()},
                                                       {"Export", buildExportSection()}};
  for (const auto& sec : sections) {
    const QString name = QString::fromUtf8(sec.first);
    auto* section = new CollapsibleSection(name, sec.second, name != "Inference" && name != "Export", panel);
    section->setObjectName("section" + name);
    panelLayout->addWidget(section);
  }
  panelLayout->addStretch(1);
  auto* scroll = new QScrollArea(this);
  scroll->setWidget(panel);
  scroll->setWidgetResizable(true);
  scroll->setMinimumWidth(340);

  auto* splitter = new QSplitter(this);
  splitter->addWidget(scroll);
  splitter->addWidget(views);
  splitter->setStretchFactor(1, 1);
  setCentralWidget(splitter);

  QMenu* edit = menuBar()->addMenu("&Edit");
  QAction* undo = edit->addAction("Undo", model_, &AnnotationModel::undo);
  undo->setShortcut(QKeySequence::Undo);
  QAction* redo = edit->addAction("Redo", model_, &AnnotationModel::redo);
  redo->setShortcuts({QKeySequence::Redo, QKeySequence(Qt::CTRL | Qt::Key_Y)});
  QMenu* file = menuBar()->addMenu("&File");
  file->addAction("Open case folder...", this, [this] {
    const QString d = QFileDialog::getExistingDirectory(this, "Case folder");
    if (!d.isEmpty()) openCase(d);
  });
  file->addAction("Quit", this, &QWidget::close, QKeySequence::Quit);

  heartbeat_.setInterval(10);
  heartbeat_.setTimerType(Qt::PreciseTimer);
  connect(&heartbeat_, &QTimer::timeout, this, [this] {
    const qint64 now = beatClock_.nsecsElapsed();
    const double gapMs = (now - lastBeat_) / 1e6;
    if (gapMs > stats_.maxStallMs) stats_.maxStallMs = gapMs;
    stats_.gapsMs.push_back(gapMs);
    lastBeat_ = now;
  });
  setAnnotationMode(ViewMode);
  resize(1500, 950);
  statusBar()->showMessage("Open a case folder (File menu or Inputs) to begin.");
}

MainWindow::~MainWindow() {
  if (worker_) worker_->requestCancel();
  if (thread_) {
    thread_->quit();
    thread_->wait();
  }
  if (inferThread_) inferThread_->wait();  // its queued result is dropped with this object
  if (exportThread_) {  // the FE API has no cancel: let the export end (its result is dropped)
    exportThread_->quit();
    exportThread_->wait();
    delete exportWorker_;
  }
  api_->infer_model_destroy(inferModel_);
  for (AvmSurface* s : surfaces_) api_->surface_destroy(s);
  api_->quadmesh_destroy(template_);
  api_->quadmesh_destroy(fitted_);
  api_->volume_destroy(volume_);
  api_->context_destroy(ctx_);
}

void MainWindow::fail(const QString& message) {
  lastError_ = message;
  std::fprintf(stderr, "avm-viewer: %s\n", message.toLocal8Bit().constData());
  statusBar()->showMessage(message);
}

QWidget* MainWindow::buildInputsSection() {
  auto* w = new QWidget;
  auto* layout = new QVBoxLayout(w);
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
  for (QPushButton* b : {openCaseBtn, openCtBtn, openSurfBtn, openTplBtn, openMeshBtn}) layout->addWidget(b);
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
    for (SliceView* s : slices_) {
      s->setWindowLevel(window_->value(), level_->value());
      s->render();
    }
  };
  connect(window_, QOverload<int>::of(&QSpinBox::valueChanged), this, applyWl);
  connect(level_, QOverload<int>::of(&QSpinBox::valueChanged), this, applyWl);
  return w;
}

QWidget* MainWindow::buildAnnotationSection() {
  auto* w = new QWidget;
  auto* layout = new QVBoxLayout(w);
  auto* modes = new QHBoxLayout;
  viewMode_ = new QRadioButton("View");
  curvesMode_ = new QRadioButton("Draw curves");
  landmarksMode_ = new QRadioButton("Place landmarks");
  curvesMode_->setObjectName("modeCurves");
  landmarksMode_->setObjectName("modeLandmarks");
  viewMode_->setObjectName("modeView");
  for (QRadioButton* r : {viewMode_, curvesMode_, landmarksMode_}) modes->addWidget(r);
  layout->addLayout(modes);
  connect(curvesMode_, &QRadioButton::toggled, this, [this](bool on) { if (on) setAnnotationMode(CurvesMode); });
  connect(landmarksMode_, &QRadioButton::toggled, this, [this](bool on) { if (on) setAnnotationMode(LandmarksMode); });
  connect(viewMode_, &QRadioButton::toggled, this, [this](bool on) { if (on) setAnnotationMode(ViewMode); });
  layout->addWidget(new QLabel("Boundary curves (click on the surface; Finish ends a curve):"));
  layout->addWidget(curves_);
  layout->addWidget(new QLabel("Landmarks (click on a surface or a slice):"));
  layout->addWidget(landmarks_);
  auto* buttons = new QHBoxLayout;
  auto* undo = new QPushButton("Undo");
  auto* redo = new QPushButton("Redo");
  auto* save = new QPushButton("Save...");
  auto* load = new QPushButton("Load...");
  undo->setObjectName("undo");
  redo->setObjectName("redo");
  for (QPushButton* b : {undo, redo, save, load}) buttons->addWidget(b);
  layout->addLayout(buttons);
  connect(undo, &QPushButton::clicked, model_, &AnnotationModel::undo);
  connect(redo, &QPushButton::clicked, model_, &AnnotationModel::redo);
  connect(save, &QPushButton::clicked, this, [this] {
    const QString d = QFileDialog::getExistingDirectory(this, "Save annotations (.mrk.json) into");
    if (!d.isEmpty()) saveAnnotations(d);
  });
  connect(load, &QPushButton::clicked, this, [this] {
    const QString d = QFileDialog::getExistingDirectory(this, "Load annotations (.mrk.json) from");
    if (!d.isEmpty()) loadAnnotations(d);
  });
  autosaveLabel_ = new QLabel("Autosave: off (no case open)");
  autosaveLabel_->setWordWrap(true);
  layout->addWidget(autosaveLabel_);
  return w;
}

void MainWindow::setAnnotationMode(AnnotationMode mode) {
  QRadioButton* r = mode == CurvesMode ? curvesMode_ : (mode == LandmarksMode ? landmarksMode_ : viewMode_);
  if (r && !r->isChecked()) {
    r->setChecked(true);  // re-enters through toggled
    return;
  }
  curves_->setEditingEnabled(mode == CurvesMode);
  landmarks_->setPlacementEnabled(mode == LandmarksMode);
  for (SliceView* s : slices_) s->setPlacementEnabled(mode == LandmarksMode);
  // the ROI box takes clicks only in View mode (annotation clicks must reach the surfaces)
  if (roiWidget_ && roiPlaced_) roiWidget_->SetProcessEvents(mode == ViewMode ? 1 : 0);
  renderAll();
}

void MainWindow::showSurface(int component) {
  const size_t c = static_cast<size_t>(component);
  surfacePd_[c] = surfaceToPolyData(*api_, surfaces_[c]);
  if (!surfaceActors_[c]) {
    surfaceActors_[c] = vtkSmartPointer<vtkActor>::New();
    auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
    surfaceActors_[c]->SetMapper(mapper);
    const QColor q = AnnotationModel::componentColor(component);
    surfaceActors_[c]->GetProperty()->SetColor(q.redF(), q.greenF(), q.blueF());
    if (component == AVM_COMPONENT_WALL) surfaceActors_[c]->GetProperty()->SetOpacity(0.45);
    renderer3d_->AddActor(surfaceActors_[c]);
    landmarks_->addPickableSurface(surfaceActors_[c]);
    // The decimated copy drawn while a fit runs: its own actor and mapper, so switching between
    // the two is a visibility flip and neither rebuilds its OpenGL buffers.
    surfaceLodActors_[c] = vtkSmartPointer<vtkActor>::New();
    surfaceLodActors_[c]->SetMapper(vtkSmartPointer<vtkPolyDataMapper>::New());
    surfaceLodActors_[c]->GetProperty()->DeepCopy(surfaceActors_[c]->GetProperty());
    surfaceLodActors_[c]->PickableOff();
    surfaceLodActors_[c]->VisibilityOff();
    renderer3d_->AddActor(surfaceLodActors_[c]);
    for (int a = 0; a < 3; ++a) {
      const double rgb[3] = {q.redF(), q.greenF(), q.blueF()};
      cutIds_[c][static_cast<size_t>(a)] = slices_[static_cast<size_t>(a)]->addCut(surfacePd_[c], rgb, 2.0);
    }
  }
  static_cast<vtkPolyDataMapper*>(surfaceActors_[c]->GetMapper())->SetInputData(surfacePd_[c]);
  surfaceLod_[c] = surfacePd_[c];
  const vtkIdType cells = surfacePd_[c]->GetNumberOfCells();
  const double lodCells = 3000.0;
  if (cells > lodCells) {
    auto decimate = vtkSmartPointer<vtkQuadricDecimation>::New();
    decimate->SetInputData(surfacePd_[c]);
    decimate->SetTargetReduction(1.0 - lodCells / static_cast<double>(cells));
    decimate->Update();
    surfaceLod_[c] = decimate->GetOutput();
  }
  static_cast<vtkPolyDataMapper*>(surfaceLodActors_[c]->GetMapper())->SetInputData(surfaceLod_[c]);
  for (int a = 0; a < 3; ++a) slices_[static_cast<size_t>(a)]->setCutInput(cutIds_[c][static_cast<size_t>(a)], surfacePd_[c]);
  curves_->setSurface(component, surfacePd_[c], surfaceActors_[c]);
}

void MainWindow::showSurfaceLod(bool lod) {
  for (size_t c = 0; c < surfaceActors_.size(); ++c)
    if (surfaceActors_[c] && surfaceLodActors_[c]) {
      surfaceActors_[c]->SetVisibility(!lod);
      surfaceLodActors_[c]->SetVisibility(lod);
    }
}

void MainWindow::updateSliceFrames() {
  if (volume_) return;
  double b[6] = {1e300, -1e300, 1e300, -1e300, 1e300, -1e300};
  bool any = false;
  for (const auto& pd : surfacePd_) {
    if (!pd) continue;
    double s[6];
    pd->GetBounds(s);
    for (int a = 0; a < 3; ++a) {
      b[2 * a] = std::min(b[2 * a], s[2 * a] - 5);
      b[2 * a + 1] = std::max(b[2 * a + 1], s[2 * a + 1] + 5);
    }
    any = true;
  }
  if (any)
    for (SliceView* s : slices_) s->setBounds(b);
}

void MainWindow::resetCamera3d() {
  renderer3d_->ResetCamera();
  vtkCamera* cam = renderer3d_->GetActiveCamera();
  // Look at the valve from the side, outflow (+z in the synthetic frame) up.
  double fp[3];
  cam->GetFocalPoint(fp);
  const double d = cam->GetDistance();
  cam->SetPosition(fp[0], fp[1] - d, fp[2] + 0.35 * d);
  cam->SetViewUp(0, 0, 1);
  renderer3d_->ResetCamera();
  renderer3d_->ResetCameraClippingRange();
}

bool MainWindow::openSurface(int component, const QString& path) {
  AvmSurface* s = nullptr;
  if (api_->surface_read(ctx_, QFile::encodeName(path).constData(), &s) != AVM_OK) {
    fail(QString::fromUtf8(api_->context_message(ctx_)));
    return false;
  }
  api_->surface_destroy(surfaces_[static_cast<size_t>(component)]);
  surfaces_[static_cast<size_t>(component)] = s;
  surfacePaths_[static_cast<size_t>(component)] = path;
  showSurface(component);
  updateSliceFrames();
  return true;
}

bool MainWindow::openCt(const QString& path) {
  if (inferThread_) {
    fail("inference is running on the open CT: wait for it before opening another");
    return false;
  }
  AvmVolume* v = nullptr;
  if (api_->volume_read(ctx_, QFile::encodeName(path).constData(), &v) != AVM_OK) {
    fail(QString::fromUtf8(api_->context_message(ctx_)));
    return false;
  }
  api_->volume_destroy(volume_);
  volume_ = v;
  auto m = vtkSmartPointer<vtkMatrix4x4>::New();
  vtkSmartPointer<vtkImageData> image = volumeToImage(*api_, v, m);
  for (SliceView* s : slices_) {
    s->setImage(image, m);
    s->setWindowLevel(window_->value(), level_->value());
  }
  // With a model installed the localiser places the ROI box straight away (in the background).
  roiPlaced_ = false;
  if (roiWidget_) roiWidget_->Off();
  placeRoi_->setEnabled(inferenceAvailable());
  runInfer_->setEnabled(false);
  if (inferenceAvailable()) localiseRoi();
  return true;
}

bool MainWindow::openTemplate(const QString& path) {
  AvmQuadMesh* m = nullptr;
  if (api_->quadmesh_read(ctx_, QFile::encodeName(path).constData(), &m) != AVM_OK) {
    fail(QString::fromUtf8(api_->context_message(ctx_)));
    return false;
  }
  api_->quadmesh_destroy(template_);
  template_ = m;
  return true;
}

bool MainWindow::openMesh(const QString& path) {
  if (thread_ || inferThread_) {
    fail("a fit or an inference is running: wait for it before opening a mesh");
    return false;
  }
  AvmQuadMesh* m = nullptr;
  if (api_->quadmesh_read(ctx_, QFile::encodeName(path).constData(), &m) != AVM_OK) {
    fail(QString::fromUtf8(api_->context_message(ctx_)));
    return false;
  }
  setCurrentMesh(m, "file");
  statusBar()->showMessage("Opened mesh " + path);
  return true;
}

bool MainWindow::openCase(const QString& dir) {
  QDir d(dir);
  if (!d.exists()) {
    fail(dir + ": no such folder");
    return false;
  }
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const QString name = c == 0 ? "wall" : QString("leaflet%1").arg(c - 1);
    if (!openSurface(c, d.filePath(name + ".vtp"))) return false;
  }
  if (QFile::exists(d.filePath("ct.nii.gz")) && !openCt(d.filePath("ct.nii.gz"))) return false;
  if (!template_ && !openTemplate(QString::fromUtf8(AVM_RESOURCES_DIR) + "/Templates/avm_template_default.vtp"))
    return false;
  caseDir_ = d.absolutePath();
  fit_->setVisible(false);
  resetCamera3d();
  // Annotations: restore the autosave of this case when there is one, then keep autosaving.
  const QString autosave = !autosaveOverride_.isEmpty()
                               ? autosaveOverride_
                               : QStandardPaths::writableLocation(QStandardPaths::AppDataLocation) + "/autosave/" +
                                     QFileInfo(caseDir_).fileName();
  const bool restore = !QDir(autosave).entryList({"*.mrk.json"}, QDir::Files).isEmpty();
  if (restore) loadAnnotations(autosave);
  model_->setAutosaveDirectory(autosave);
  autosaveLabel_->setText(QString("Autosave after every edit: %1%2").arg(autosave, restore ? " (restored)" : ""));
  inputsLabel_->setText(QString("Case %1: 4 surfaces%2, template %3 nodes")
                            .arg(caseDir_, volume_ ? ", CT" : "")
                            .arg(api_->quadmesh_point_count(template_)));
  statusBar()->showMessage("Loaded " + caseDir_);
  renderAll();
  return true;
}

bool MainWindow::loadAnnotations(const QString& dir) {
  QString err;
  if (!model_->load(dir, &err)) {
    fail(err);
    return false;
  }
  curves_->recomputePaths();
  curves_->setActiveCurve(curves_->activeCurve());
  renderAll();
  return true;
}

bool MainWindow::saveAnnotations(const QString& dir) {
  QString err;
  if (!model_->save(dir, &err)) {
    fail(err);
    return false;
  }
  statusBar()->showMessage("Annotations saved to " + dir);
  return true;
}

void MainWindow::renderAll() {
  view3d_->renderWindow()->Render();
  for (SliceView* s : slices_) s->render();
}

}  // namespace avm
