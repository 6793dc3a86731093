// The Inference panel: the shipped UNet-Disp model (avm_infer.h through the plugin table) on
// the open CT. The ROI is the network's crop: a cube of fixed size (crop voxels x spacing) that
// the user moves; the localiser places it when a CT is opened.
#pragma once

#include "ViewerScene.h"

#include <vtkSmartPointer.h>

#include <QWidget>

#include <array>

class QCheckBox;
class QLabel;
class QProgressBar;
class QPushButton;
class QThread;
class vtkBoxRepresentation;
class vtkBoxWidget2;
class vtkPolyData;

namespace avm {

class InferencePanel : public QWidget {
  Q_OBJECT
 public:
  InferencePanel(ViewerScene* scene, QWidget* parent = nullptr);
  ~InferencePanel() override;

  bool inferenceAvailable() const;           // a CT is open and a model is installed
  bool inferenceBusy() const { return inferThread_ != nullptr; }
  bool localiseRoi();                        // start the localiser (worker thread); places the ROI
  bool startInference();                     // start UNet-Disp on the ROI crop (worker thread)
  bool roiPlaced() const { return roiPlaced_; }
  void roiCentre(double c[3]) const;
  double roiHalfExtent() const { return roiHalf_; }
  void setRoiCentre(const double c[3]);      // move the ROI (as a drag of the box does)
  vtkBoxWidget2* roiWidget() const;
  double lastInferenceMs() const { return inferMs_; }
  double lastLocaliseMs() const { return localiseMs_; }
  // Number of line cells of the ROI outline on slice view axis (tests).
  int roiOutlineLines(int axis) const;
  // Use another model (an .onnx with its sidecar); not while a job runs.
  bool setModelPath(const QString& onnx);
  // The last prediction's check of the CT against the model's training data (avm_infer_domain.h):
  // its warnings are shown in the panel and the status bar; the prediction is kept.
  const AvmInferDomain& lastDomain() const { return domain_; }
  // Which localiser the loaded model runs on this CT and why (avm_infer_model_for_ct: the shipped
  // model's, or the any-field-of-view model's for a CT larger than its training CTs); empty before.
  QString localiserSummary() const { return localiserSummary_; }
  // Test-time refinement after the network (avm_refine.h, the check box "Refine onto the CT"):
  // off by default (it adds 2-3 s of CPU); its progress shows in the panel, one step per iteration.
  void setRefine(bool on);
  bool refineEnabled() const;
  // The last run's refinement: iterations reported through the progress callback (0 when off)
  // and its report (zeros when off).
  int lastRefineProgressSteps() const { return refineSteps_; }
  const AvmRefineReport& lastRefineReport() const { return refineReport_; }

 signals:
  void roiPlacedSignal();
  void inferenceFinished(int status);

 private:
  void onVolumeChanged();
  void setupRoiWidget();
  void onRoiMoved();
  void updateRoiOutline();
  void runInferenceJob(bool localiseOnly);
  QString modelPath() const;

  ViewerScene* scene_;
  const AvmPluginApi* api_;
  AvmInferModel* inferModel_ = nullptr;  // used only by the inference thread while it runs
  QThread* inferThread_ = nullptr;
  QLabel* inferStatus_ = nullptr;
  QLabel* domainNote_ = nullptr;
  QString modelPath_;
  QString localiserSummary_;
  AvmInferDomain domain_{};
  QPushButton* placeRoi_ = nullptr;
  QPushButton* runInfer_ = nullptr;
  QCheckBox* refine_ = nullptr;
  QProgressBar* refineProgress_ = nullptr;
  int refineSteps_ = 0;
  AvmRefineReport refineReport_{};
  vtkSmartPointer<vtkBoxWidget2> roiWidget_;
  vtkSmartPointer<vtkBoxRepresentation> roiRep_;
  vtkSmartPointer<vtkPolyData> roiPd_;
  std::array<int, 3> roiCutIds_{{-1, -1, -1}};
  double roiC_[3] = {0, 0, 0};
  double roiHalf_ = 0;
  bool roiPlaced_ = false;
  double inferMs_ = -1, localiseMs_ = -1;
};

}  // namespace avm
