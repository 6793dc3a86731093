#include "MainWindow.h"

#include "CollapsibleSection.h"
#include "Panels/AnnotationPanel.h"
#include "Panels/ExportPanel.h"
#include "Panels/FittingPanel.h"
#include "Panels/InferencePanel.h"
#include "Panels/InputsPanel.h"
#include "SliceView.h"

#include <QAction>
#include <QFileDialog>
#include <QGridLayout>
#include <QLabel>
#include <QMenuBar>
#include <QScrollArea>
#include <QSplitter>
#include <QStatusBar>
#include <QVBoxLayout>

namespace avm {

MainWindow::MainWindow(const AvmPluginApi* api, const QString& modulePath, QWidget* parent)
    : QMainWindow(parent), scene_(std::make_unique<ViewerScene>(api, this)) {
  setWindowTitle("AorticValveMesher");
  scene_->setStatusBar(statusBar());

  auto* views = new QWidget(this);
  auto* grid = new QGridLayout(views);
  grid->setContentsMargins(0, 0, 0, 0);
  grid->setSpacing(2);
  grid->addWidget(scene_->view3d(), 0, 0);
  grid->addWidget(scene_->sliceView(SliceView::Axial), 0, 1);
  grid->addWidget(scene_->sliceView(SliceView::Coronal), 1, 0);
  grid->addWidget(scene_->sliceView(SliceView::Sagittal), 1, 1);

  auto* panel = new QWidget(this);
  auto* panelLayout = new QVBoxLayout(panel);
  auto* title = new QLabel(QString("<b>Aortic Valve Mesher</b><br><small>logic module %1 (interface %2)<br>%3</small>")
                               .arg(api->module_version)
                               .arg(api->interface_version)
                               .arg(modulePath),
                           panel);
  title->setWordWrap(true);
  panelLayout->addWidget(title);
  inputs_ = new InputsPanel(scene_.get());
  annotation_ = new AnnotationPanel(scene_.get());
  fitting_ = new FittingPanel(scene_.get());
  inference_ = new InferencePanel(scene_.get());
  export_ = new ExportPanel(scene_.get());
  const std::pair<const char*, QWidget*> sections[] = {
      {"Inputs", inputs_}, {"Annotation", annotation_}, {"Fitting", fitting_}, {"Inference", inference_}, {"Export", export_}};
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
  panelScroll_ = scroll;

  auto* splitter = new QSplitter(this);
  splitter->addWidget(scroll);
  splitter->addWidget(views);
  splitter->setStretchFactor(1, 1);
  setCentralWidget(splitter);

  // The panels' links: a fit's measurements (and a request to measure) go to the Export panel.
  connect(fitting_, &FittingPanel::measuresReady, export_, &ExportPanel::showMeasures);
  connect(fitting_, &FittingPanel::measureRequested, export_, [this] { export_->measureMesh(); });
  connect(fitting_, &FittingPanel::fitFinished, this, &MainWindow::fitFinished);
  connect(inference_, &InferencePanel::roiPlacedSignal, this, &MainWindow::roiPlacedSignal);
  connect(inference_, &InferencePanel::inferenceFinished, this, &MainWindow::inferenceFinished);
  connect(export_, &ExportPanel::feExportFinished, this, &MainWindow::feExportFinished);

  QMenu* edit = menuBar()->addMenu("&Edit");
  QAction* undo = edit->addAction("Undo", scene_->model(), &AnnotationModel::undo);
  undo->setShortcut(QKeySequence::Undo);
  QAction* redo = edit->addAction("Redo", scene_->model(), &AnnotationModel::redo);
  redo->setShortcuts({QKeySequence::Redo, QKeySequence(Qt::CTRL | Qt::Key_Y)});
  QMenu* file = menuBar()->addMenu("&File");
  file->addAction("Open case folder...", this, [this] {
    const QString d = QFileDialog::getExistingDirectory(this, "Case folder");
    if (!d.isEmpty()) inputs_->openCase(d);
  });
  QAction* openSeg = file->addAction("Open segmentation...", this, [this] {
    const QString f = QFileDialog::getOpenFileName(this, "Segmentation (label map or Slicer .seg.nrrd)", QString(),
                                                   "Segmentations (*.seg.nrrd *.nii *.nii.gz *.nrrd *.nhdr *.mha *.mhd)");
    if (!f.isEmpty()) inputs_->openSegmentation(f);
  });
  openSeg->setObjectName("actionOpenSegmentation");
  file->addAction("Quit", this, &QWidget::close, QKeySequence::Quit);

  annotation_->setAnnotationMode(ViewerScene::ViewMode);
  resize(1500, 950);
  statusBar()->showMessage("Open a case folder (File menu or Inputs) to begin.");
}

MainWindow::~MainWindow() {
  // The panels end their jobs (threads that read the scene's data) before the scene goes.
  delete panelScroll_;
  scene_.reset();
}

CurveAnnotationWidget* MainWindow::curveWidget() const { return annotation_->curveWidget(); }
LandmarkPlacementWidget* MainWindow::landmarkWidget() const { return annotation_->landmarkWidget(); }

}  // namespace avm
