// Runs avm_fit_run in a worker thread. Every progress callback copies the current node
// positions into the latest frame (under a mutex) and tells the GUI a frame is waiting; the
// GUI takes the newest frame when it gets to it, so the solver never waits for drawing.
// Cancel is an atomic flag the next callback returns.
#pragma once

#include <avm/avm_plugin.h>

#include <QElapsedTimer>
#include <QObject>
#include <QString>

#include <atomic>
#include <mutex>
#include <vector>

namespace avm {

struct FitFrame {
  int stage = 0;
  QString stageName;
  int iteration = 0;
  double fraction = 0.0;
  double cost = 0.0;
  double meanDistance = -1.0;
  std::vector<double> points;
};

class FitWorker : public QObject {
  Q_OBJECT
 public:
  // Takes ownership of templ and targets.
  FitWorker(const AvmPluginApi* api, AvmQuadMesh* templ, AvmFitTargets* targets);
  ~FitWorker() override;
  void requestCancel() {
    cancelClock_.start();
    cancel_.store(true);
  }
  // Milliseconds from requestCancel() to the progress callback that returned "stop" (-1: none yet).
  double cancelAckMs() const { return cancelAckNs_.load() / 1e6; }
  // Copy out the newest frame if one arrived since the last call.
  bool takeFrame(FitFrame* frame);
  // After finished(): the fitted (or, after Cancel, the last consistent) mesh; caller owns it.
  AvmQuadMesh* takeResult();
  int callbackCount() const { return callbacks_.load(); }

 public slots:
  void run();

 signals:
  void frameReady();
  void finished(int status, const QString& message);

 private:
  static int onProgress(void* self, const AvmFitProgress* progress);

  const AvmPluginApi* api_;
  AvmQuadMesh* templ_;
  AvmFitTargets* targets_;
  AvmQuadMesh* result_ = nullptr;
  std::mutex mutex_;
  FitFrame latest_;
  bool fresh_ = false;
  std::atomic<bool> pending_{false};
  std::atomic<bool> cancel_{false};
  std::atomic<int> callbacks_{0};
  QElapsedTimer cancelClock_;
  std::atomic<long long> cancelAckNs_{-1000000};
};

}  // namespace avm
