// The Inference panel. The ROI is the network's crop, a cube of fixed size (crop voxels x
// spacing, from the model): a vtkBoxWidget2 in the 3D view that can be moved (not scaled or
// rotated: the network only takes that crop), and its outline on the slices. Localisation
// places it automatically when a CT is opened and a model is installed; Run predicts the mesh
// from the crop. Both run in a worker thread (model load, localiser, crop, UNet-Disp, node
// mapping); the GUI thread only places the box and shows the mesh.
#include "InferencePanel.h"

#include "SliceView.h"

#include <vtkBoxRepresentation.h>
#include <vtkBoxWidget2.h>
#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkCubeSource.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderWindowInteractor.h>

#include <QCheckBox>
#include <QElapsedTimer>
#include <QFile>
#include <QFileInfo>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>
#include <QThread>
#include <QVBoxLayout>

#include <array>
#include <cmath>
#include <cstdio>
#include <string>

namespace avm {

QString InferencePanel::modelPath() const {
  return !modelPath_.isEmpty() ? modelPath_ : QString::fromUtf8(AVM_RESOURCES_DIR) + "/Models/avm_unetdisp.onnx";
}

bool InferencePanel::setModelPath(const QString& onnx) {
  if (inferThread_) return false;
  api_->infer_model_destroy(inferModel_);
  inferModel_ = nullptr;
  modelPath_ = onnx;
  return true;
}

bool InferencePanel::inferenceAvailable() const {
  return scene_->volume() != nullptr && QFile::exists(modelPath()) && api_->infer_run != nullptr;
}

vtkBoxWidget2* InferencePanel::roiWidget() const { return roiWidget_; }

int InferencePanel::roiOutlineLines(int axis) const {
  if (!roiPlaced_ || axis < 0 || axis > 2) return 0;
  vtkPolyData* lines = scene_->sliceView(axis)->cutOutput(roiCutIds_[static_cast<size_t>(axis)]);
  return lines ? static_cast<int>(lines->GetNumberOfLines()) : 0;
}

void InferencePanel::roiCentre(double c[3]) const {
  for (int k = 0; k < 3; ++k) c[k] = roiC_[k];
}

InferencePanel::InferencePanel(ViewerScene* scene, QWidget* parent) : QWidget(parent), scene_(scene), api_(scene->api()) {
  auto* layout = new QVBoxLayout(this);
  inferStatus_ = new QLabel;
  inferStatus_->setObjectName("inferenceStatus");
  inferStatus_->setWordWrap(true);
  layout->addWidget(inferStatus_);
  domainNote_ = new QLabel;
  domainNote_->setObjectName("inferenceDomain");
  domainNote_->setWordWrap(true);
  domainNote_->hide();
  layout->addWidget(domainNote_);
  placeRoi_ = new QPushButton("Place ROI box (localisation)");
  placeRoi_->setObjectName("placeRoi");
  runInfer_ = new QPushButton("Run inference (UNet-Disp on the ROI)");
  runInfer_->setObjectName("runInference");
  refine_ = new QCheckBox("Refine onto the CT (test-time, about 2-3 s more)");
  refine_->setObjectName("refineInference");
  refine_->setToolTip("After the network, pull the mesh onto the CT's edges (avm_refine.h): wall nodes to the "
                      "blood-to-wall edge, leaflet nodes to the darker sheet in the blood, kept smooth.");
  refineProgress_ = new QProgressBar;
  refineProgress_->setObjectName("refineProgress");
  refineProgress_->hide();
  layout->addWidget(placeRoi_);
  layout->addWidget(refine_);
  layout->addWidget(runInfer_);
  layout->addWidget(refineProgress_);
  connect(placeRoi_, &QPushButton::clicked, this, [this] { localiseRoi(); });
  connect(runInfer_, &QPushButton::clicked, this, [this] { startInference(); });
  placeRoi_->setEnabled(false);
  runInfer_->setEnabled(false);
  const bool haveModel = QFile::exists(modelPath());
  inferStatus_->setText(haveModel ? QString("Model: %1. Open a CT: the localiser places the ROI box (drag it in the 3D "
                                            "view to adjust), then Run.")
                                        .arg(QFileInfo(modelPath()).fileName())
                                  : QString("<b>No network model is installed</b> (%1 is missing): annotate and fit instead.")
                                        .arg(modelPath()));
  connect(scene_, &ViewerScene::volumeChanged, this, &InferencePanel::onVolumeChanged);
  connect(scene_, &ViewerScene::annotationModeChanged, this, [this](int mode) {
    if (roiWidget_ && roiPlaced_) roiWidget_->SetProcessEvents(mode == ViewerScene::ViewMode ? 1 : 0);
  });
}

void InferencePanel::setRefine(bool on) { refine_->setChecked(on); }
bool InferencePanel::refineEnabled() const { return refine_->isChecked(); }

InferencePanel::~InferencePanel() {
  if (inferThread_) inferThread_->wait();  // its queued result is dropped with this object
  api_->infer_model_destroy(inferModel_);
}

void InferencePanel::onVolumeChanged() {
  // With a model installed the localiser places the ROI box straight away (in the background).
  // The shipped model is chosen again for each CT: a CT larger than its training CTs gets the
  // any-field-of-view model (avm_infer_model_for_ct); a model the user named is kept.
  if (!inferThread_ && modelPath_.isEmpty()) {
    api_->infer_model_destroy(inferModel_);
    inferModel_ = nullptr;
    localiserSummary_.clear();
  }
  roiPlaced_ = false;
  if (roiWidget_) roiWidget_->Off();
  placeRoi_->setEnabled(inferenceAvailable());
  runInfer_->setEnabled(false);
  if (inferenceAvailable()) localiseRoi();
}

void InferencePanel::setupRoiWidget() {
  if (roiWidget_) return;
  roiRep_ = vtkSmartPointer<vtkBoxRepresentation>::New();
  roiRep_->SetPlaceFactor(1.0);
  roiRep_->SetHandleSize(4.0);
  roiRep_->GetOutlineProperty()->SetColor(1.0, 0.55, 0.1);
  roiRep_->GetOutlineProperty()->SetLineWidth(2.0);
  roiRep_->GetSelectedOutlineProperty()->SetColor(1.0, 0.85, 0.2);
  roiRep_->GetSelectedOutlineProperty()->SetLineWidth(2.0);
  roiRep_->OutlineCursorWiresOff();
  roiWidget_ = vtkSmartPointer<vtkBoxWidget2>::New();
  roiWidget_->SetInteractor(scene_->view3d()->interactor());
  roiWidget_->SetRepresentation(roiRep_);
  // The crop has the network's size and axes: move only.
  roiWidget_->RotationEnabledOff();
  roiWidget_->ScalingEnabledOff();
  roiWidget_->MoveFacesEnabledOff();
  roiWidget_->SetPriority(0.6f);
  auto moved = vtkSmartPointer<vtkCallbackCommand>::New();
  moved->SetClientData(this);
  moved->SetCallback([](vtkObject*, unsigned long, void* self, void*) { static_cast<InferencePanel*>(self)->onRoiMoved(); });
  roiWidget_->AddObserver(vtkCommand::InteractionEvent, moved);
  roiWidget_->AddObserver(vtkCommand::EndInteractionEvent, moved);
  roiPd_ = vtkSmartPointer<vtkPolyData>::New();
  for (size_t a = 0; a < 3; ++a) {
    const double rgb[3] = {1.0, 0.55, 0.1};
    roiCutIds_[a] = scene_->sliceViews()[a]->addCut(roiPd_, rgb, 1.5);
  }
}

void InferencePanel::updateRoiOutline() {
  auto cube = vtkSmartPointer<vtkCubeSource>::New();
  cube->SetCenter(roiC_);
  cube->SetXLength(2 * roiHalf_);
  cube->SetYLength(2 * roiHalf_);
  cube->SetZLength(2 * roiHalf_);
  cube->Update();
  roiPd_->DeepCopy(cube->GetOutput());
}

void InferencePanel::setRoiCentre(const double c[3]) {
  setupRoiWidget();
  for (int k = 0; k < 3; ++k) roiC_[k] = c[k];
  const double b[6] = {c[0] - roiHalf_, c[0] + roiHalf_, c[1] - roiHalf_, c[1] + roiHalf_, c[2] - roiHalf_, c[2] + roiHalf_};
  roiRep_->PlaceWidget(const_cast<double*>(b));
  roiWidget_->On();
  roiWidget_->SetProcessEvents(scene_->annotationMode() == ViewerScene::ViewMode ? 1 : 0);
  roiPlaced_ = true;
  updateRoiOutline();
  for (SliceView* s : scene_->sliceViews()) s->setSliceThrough(roiC_);
  runInfer_->setEnabled(!inferThread_);
  inferStatus_->setText(QString("ROI: centre (%1, %2, %3) mm LPS, %4 mm cube. Drag the box's centre handle in the 3D "
                                "view to move it, then Run.")
                            .arg(roiC_[0], 0, 'f', 1)
                            .arg(roiC_[1], 0, 'f', 1)
                            .arg(roiC_[2], 0, 'f', 1)
                            .arg(2 * roiHalf_, 0, 'f', 1));
  scene_->renderAll();
}

void InferencePanel::onRoiMoved() {
  // The box was dragged: its centre is the new crop centre; the size stays the network's.
  double* b = roiRep_->GetBounds();
  const double c[3] = {0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5])};
  for (int k = 0; k < 3; ++k) roiC_[k] = c[k];
  updateRoiOutline();
  for (SliceView* s : scene_->sliceViews()) s->render();
  inferStatus_->setText(QString("ROI: centre (%1, %2, %3) mm LPS (moved by hand), %4 mm cube.")
                            .arg(roiC_[0], 0, 'f', 1)
                            .arg(roiC_[1], 0, 'f', 1)
                            .arg(roiC_[2], 0, 'f', 1)
                            .arg(2 * roiHalf_, 0, 'f', 1));
}

bool InferencePanel::localiseRoi() {
  if (!inferenceAvailable()) {
    scene_->fail(scene_->volume() ? "no network model is installed (Resources/Models/avm_unetdisp.onnx)" : "open a CT before placing the ROI");
    return false;
  }
  if (inferThread_) return false;
  runInferenceJob(true);
  return true;
}

bool InferencePanel::startInference() {
  if (!inferenceAvailable()) {
    scene_->fail(scene_->volume() ? "no network model is installed (Resources/Models/avm_unetdisp.onnx)" : "open a CT before inference");
    return false;
  }
  if (!roiPlaced_) {
    scene_->fail("place the ROI box first (Place ROI box)");
    return false;
  }
  if (inferThread_ || scene_->fitBusy()) return false;
  runInferenceJob(false);
  return true;
}

// One job on a worker thread: load the model on first use, then either the localiser (the ROI
// centre) or the whole prediction from the ROI centre. The result comes back as a queued call.
void InferencePanel::runInferenceJob(bool localiseOnly) {
  placeRoi_->setEnabled(false);
  runInfer_->setEnabled(false);
  scene_->setInferenceBusy(true);
  inferStatus_->setText(localiseOnly ? "Localising the valve..." : "Predicting the mesh from the ROI crop...");
  const double centre[3] = {roiC_[0], roiC_[1], roiC_[2]};
  const std::string model = QFile::encodeName(modelPath()).toStdString();
  const std::string templ =
      QFile::encodeName(QString::fromUtf8(AVM_RESOURCES_DIR) + "/Templates/avm_template_default.vtp").toStdString();
  const std::string anyfov =
      QFile::encodeName(QString::fromUtf8(AVM_RESOURCES_DIR) + "/Models/avm_unetdisp_anyfov.onnx").toStdString();
  const bool chooseForCt = modelPath_.isEmpty();
  const bool refine = !localiseOnly && refine_->isChecked() && api_->infer_refine != nullptr;
  const AvmVolume* ct = scene_->volume();
  AvmRefineParams params{};
  if (refine) api_->refine_params_default(&params);
  refineSteps_ = 0;
  refineReport_ = AvmRefineReport{};
  refine_->setEnabled(false);
  refineProgress_->setRange(0, params.iterations);
  refineProgress_->setValue(0);
  inferThread_ = QThread::create([this, localiseOnly, centre, model, templ, anyfov, chooseForCt, ct, refine, params] {
    QElapsedTimer clock;
    clock.start();
    AvmContext* ctx = api_->context_create();
    AvmStatus st = AVM_OK;
    char summary[1024] = "";
    if (!inferModel_) {
      AvmQuadMesh* t = nullptr;
      st = api_->quadmesh_read(ctx, templ.c_str(), &t);
      if (st == AVM_OK) st = api_->infer_model_load(ctx, model.c_str(), t, &inferModel_);
      if (st == AVM_OK && chooseForCt)
        st = api_->infer_model_for_ct(ctx, &inferModel_, t, ct, anyfov.c_str(), nullptr, summary, sizeof summary);
      else if (st == AVM_OK)
        std::snprintf(summary, sizeof summary, "the model's (%s, chosen by the user)", model.c_str());
      api_->quadmesh_destroy(t);
    }
    double c[3] = {centre[0], centre[1], centre[2]};
    double half = 0;
    AvmQuadMesh* mesh = nullptr;
    if (st == AVM_OK) {
      half = 0.5 * api_->infer_crop_spacing(inferModel_) * (api_->infer_crop_size(inferModel_) - 1);
      if (localiseOnly)
        st = api_->infer_localise(ctx, inferModel_, ct, c);
      else
        st = api_->infer_run(ctx, inferModel_, ct, c, &mesh, nullptr);
    }
    AvmRefineReport report{};
    if (st == AVM_OK && refine) { // progress goes to the GUI thread as queued calls
      QMetaObject::invokeMethod(this, [this] {
        inferStatus_->setText("Refining the predicted mesh onto the CT...");
        refineProgress_->show();
      }, Qt::QueuedConnection);
      auto progress = [](void* user, int32_t it, int32_t n, double move, size_t evidence) {
        auto* self = static_cast<InferencePanel*>(user);
        QMetaObject::invokeMethod(self, [self, it, n, move, evidence] {
          ++self->refineSteps_;
          self->refineProgress_->setValue(it);
          self->inferStatus_->setText(QString("Refining onto the CT: iteration %1 of %2, nodes moved %3 mm on average, "
                                              "%4 with evidence")
                                          .arg(it).arg(n).arg(move, 0, 'f', 3).arg(static_cast<qulonglong>(evidence)));
        }, Qt::QueuedConnection);
      };
      st = api_->infer_refine(ctx, ct, &params, mesh, &report, progress, this);
    }
    AvmInferDomain domain{};
    if (st == AVM_OK && !localiseOnly) domain = *api_->infer_last_domain(inferModel_);
    const QString message = st == AVM_OK ? QString() : QString::fromUtf8(api_->context_message(ctx));
    api_->context_destroy(ctx);
    const double ms = clock.nsecsElapsed() / 1e6;
    const std::array<double, 3> cc{{c[0], c[1], c[2]}};
    const QString localiser = QString::fromUtf8(summary);
    QMetaObject::invokeMethod(this, [this, st, message, localiseOnly, cc, half, mesh, ms, domain, localiser, refine, report] {
      inferThread_->wait();
      inferThread_->deleteLater();
      inferThread_ = nullptr;
      refine_->setEnabled(true);
      refineProgress_->hide();
      refineReport_ = report;
      placeRoi_->setEnabled(inferenceAvailable());
      scene_->setInferenceBusy(false);
      if (st != AVM_OK) {
        api_->quadmesh_destroy(mesh);
        inferStatus_->setText("Inference failed: " + message);
        runInfer_->setEnabled(roiPlaced_);
        scene_->fail(message);
        emit inferenceFinished(static_cast<int>(st));
        return;
      }
      if (!localiser.isEmpty()) localiserSummary_ = localiser;
      if (localiseOnly) {
        localiseMs_ = ms;
        roiHalf_ = half;
        setRoiCentre(cc.data());
        inferStatus_->setText(QString("ROI placed by the localiser: %1. Drag the box in the 3D view to adjust, then Run.")
                                  .arg(localiserSummary_.toHtmlEscaped()));
        scene_->status(QString("ROI placed by the localiser in %1 ms (%2)").arg(ms, 0, 'f', 0).arg(localiserSummary_));
        emit roiPlacedSignal();
        emit inferenceFinished(AVM_OK);
        return;
      }
      inferMs_ = ms;
      runInfer_->setEnabled(true);
      scene_->setCurrentMesh(mesh, "inference");
      inferStatus_->setText(QString("Predicted mesh (UNet-Disp%5) from the ROI at (%1, %2, %3) in %4 ms.")
                                .arg(cc[0], 0, 'f', 1)
                                .arg(cc[1], 0, 'f', 1)
                                .arg(cc[2], 0, 'f', 1)
                                .arg(ms, 0, 'f', 0)
                                .arg(refine ? QString(", refined onto the CT in %1 iterations: nodes moved %2 mm on "
                                                      "average").arg(report.iterations).arg(report.mean_move_mm, 0, 'f', 2)
                                            : QString()));
      // What the model knows: warnings when this CT is outside its training data (never refused).
      domain_ = domain;
      if (domain.n_warnings > 0) {
        QStringList w;
        for (int i = 0; i < domain.n_warnings; ++i) w << QString::fromUtf8(domain.warnings[i]);
        domainNote_->setText(QString("<b>This CT is outside the model's training data</b>; the prediction may be "
                                     "poor:<br>%1").arg(w.join("<br>").toHtmlEscaped().replace("&lt;br&gt;", "<br>")));
        domainNote_->setStyleSheet("color: #a03c00;");
        scene_->status(QString("Inference: %1 warning%2: %3").arg(w.size()).arg(w.size() == 1 ? "" : "s", w.join("; ")));
      } else if (!domain.known) {
        domainNote_->setText("The model's sidecar records no training data: whether this CT is like the ones it "
                             "learned from is not known.");
        domainNote_->setStyleSheet("color: #606060;");
      } else {
        domainNote_->setText("This CT is within the model's training data (spacing, field of view, intensities).");
        domainNote_->setStyleSheet("");
      }
      domainNote_->show();
      emit inferenceFinished(AVM_OK);
    }, Qt::QueuedConnection);
  });
  inferThread_->start();
}

}  // namespace avm
