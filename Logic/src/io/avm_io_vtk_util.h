/* Private helpers shared by the VTK IO bridges (avm_io_*.cxx). C++17 only, not installed.
 *
 * VTK reports problems through vtkErrorMacro/vtkWarningMacro, which print to stderr unless
 * someone listens. The library must never print, and it must turn what VTK said into the
 * message of an AvmStatus. So every IO call opens a VtkMessages scope:
 *   - the readers and writers it creates are watched with a vtkCallbackCommand (an observer
 *     on ErrorEvent/WarningEvent stops VTK from printing the message and hands it to us);
 *   - objects VTK creates internally (XML parsers, executives) have no observer, so their
 *     messages reach the global vtkOutputWindow. We install, once, a forwarding output window
 *     that records those messages into the calling thread's open scope, and passes every
 *     message outside a scope on to the window that was installed before (so a host such as
 *     Slicer still sees VTK messages of its own code). VTK 9 also copies such messages to
 *     its vtkLogger's stderr sink; we switch that sink off once, since the forwarded window
 *     prints them anyway.
 * These two process-wide VTK settings are the only global state the library touches; they
 * are set under a mutex and never undone (undoing them would race other threads' scopes).
 */
#ifndef AVM_VTK_IO_UTIL_H
#define AVM_VTK_IO_UTIL_H

#include "avm_internal.h"

#include <cerrno>
#include <cstring>
#include <mutex>
#include <new>
#include <stdexcept>
#include <string>
#include <type_traits>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkLogger.h>
#include <vtkObject.h>
#include <vtkOutputWindow.h>
#include <vtkSmartPointer.h>

namespace avm_vtk {

// Reduces one VTK message ("ERROR: In file.cxx, line 12\nvtkClass (0x55..): text\n\n") to
// one line a user can read: "vtkClass: text". Source locations and addresses mean nothing
// to a user and would make messages differ between runs.
inline std::string one_line(const char* vtk_text) {
  std::string s = vtk_text ? vtk_text : "";
  for (const char* lead : {"ERROR: In ", "Warning: In ", "Generic Warning: In "})
    if (s.rfind(lead, 0) == 0) {
      size_t nl = s.find('\n');
      s = nl == std::string::npos ? std::string() : s.substr(nl + 1);
      break;
    }
  for (size_t at = s.find(" (0x"); at != std::string::npos; at = s.find(" (0x", at)) {
    size_t close = s.find(')', at);
    if (close == std::string::npos) break;
    s.erase(at, close + 1 - at);
  }
  std::string out;
  bool space = false;
  for (char c : s) {
    // Every control character is a blank: VTK quotes raw file bytes (a binary file read as
    // text), and a vertical tab or form feed would break the message into several lines.
    bool blank = (unsigned char)c < 0x20 || c == 0x7f || c == ' ';
    if (blank) {
      space = !out.empty();
      continue;
    }
    if (space) out += ' ';
    space = false;
    out += c;
  }
  if (out.size() > 400) out = out.substr(0, 397) + "...";
  return out;
}

class VtkMessages;

// The innermost open scope of this thread (nullptr when none).
inline VtkMessages*& current_scope() {
  thread_local VtkMessages* scope = nullptr;
  return scope;
}

// What VTK reported during one IO call: the first error and the first warning.
class VtkMessages {
 public:
  VtkMessages();
  ~VtkMessages() { current_scope() = previous_; }
  VtkMessages(const VtkMessages&) = delete;
  VtkMessages& operator=(const VtkMessages&) = delete;

  // Listen to obj's errors and warnings (and keep VTK from printing them).
  void watch(vtkObject* obj) {
    if (!obj) return;
    obj->AddObserver(vtkCommand::ErrorEvent, callback_);
    obj->AddObserver(vtkCommand::WarningEvent, callback_);
  }

  void record(bool is_error, const char* text) {
    std::string line = one_line(text);
    if (line.empty()) return;
    if (!is_error) {
      if (warning_.empty()) warning_ = line;
      return;
    }
    any_error_ = true;
    // The executive's "returned failure for request" only repeats that a reader failed;
    // the reader's own words say why, so prefer them.
    bool echo = line.find("returned failure for request") != std::string::npos;
    if (echo) {
      if (echo_.empty()) echo_ = line;
    } else if (error_.empty()) {
      error_ = line;
    }
  }

  bool has_error() const { return any_error_; }

  // The most telling thing VTK said, or fallback when it said nothing.
  std::string describe(const char* fallback) const {
    if (!error_.empty()) return error_;
    if (!echo_.empty()) return echo_;
    if (!warning_.empty()) return warning_;
    return fallback;
  }

 private:
  static void on_event(vtkObject*, unsigned long event, void* client, void* call) {
    static_cast<VtkMessages*>(client)->record(event == vtkCommand::ErrorEvent, static_cast<const char*>(call));
  }

  VtkMessages* previous_ = nullptr;
  bool any_error_ = false;
  std::string error_, echo_, warning_;
  vtkSmartPointer<vtkCallbackCommand> callback_;
};

// The output window that records into the open scope of the calling thread and forwards
// everything else to the window it replaced.
class ForwardingOutputWindow : public vtkOutputWindow {
 public:
  vtkTypeMacro(ForwardingOutputWindow, vtkOutputWindow);
  static ForwardingOutputWindow* New() {
    auto* w = new ForwardingOutputWindow;
    w->InitializeObjectBase();
    return w;
  }
  void SetTarget(vtkOutputWindow* target) { target_ = target; }
  vtkOutputWindow* GetTarget() const { return target_; }

  void DisplayText(const char* t) override {
    if (!current_scope() && target_) target_->DisplayText(t);
  }
  void DisplayErrorText(const char* t) override {
    if (VtkMessages* m = current_scope()) m->record(true, t);
    else if (target_) target_->DisplayErrorText(t);
  }
  void DisplayWarningText(const char* t) override {
    if (VtkMessages* m = current_scope()) m->record(false, t);
    else if (target_) target_->DisplayWarningText(t);
  }
  void DisplayGenericWarningText(const char* t) override {
    if (VtkMessages* m = current_scope()) m->record(false, t);
    else if (target_) target_->DisplayGenericWarningText(t);
  }
  void DisplayDebugText(const char* t) override {
    if (!current_scope() && target_) target_->DisplayDebugText(t);
  }

 private:
  ForwardingOutputWindow() = default;
  vtkSmartPointer<vtkOutputWindow> target_;
};

// Makes sure the forwarding window is VTK's output window (a host may have replaced it
// since the last call) and that vtkLogger does not echo to stderr.
inline void install_forwarding_window() {
  static std::mutex lock;
  static ForwardingOutputWindow* forwarder = nullptr;  // one reference kept for the process
  std::lock_guard<std::mutex> guard(lock);
  vtkOutputWindow* current = vtkOutputWindow::GetInstance();
  if (forwarder && current == forwarder) return;
  if (!forwarder) forwarder = ForwardingOutputWindow::New();
  forwarder->SetTarget(current);  // holds current alive: SetInstance releases VTK's reference
  vtkOutputWindow::SetInstance(forwarder);
  vtkLogger::SetStderrVerbosity(vtkLogger::VERBOSITY_OFF);
}

inline VtkMessages::VtkMessages() : callback_(vtkSmartPointer<vtkCallbackCommand>::New()) {
  install_forwarding_window();
  callback_->SetCallback(&VtkMessages::on_event);
  callback_->SetClientData(this);
  previous_ = current_scope();
  current_scope() = this;
}

// Rewrites the context's message as "<path>: <message>" keeping its status: the data
// model's setters name the fault but not the file it came from.
inline AvmStatus prefix_with_path(AvmContext* ctx, const char* path) {
  AvmStatus st = avm_context_status(ctx);
  if (st == AVM_OK) st = AVM_ERR_INTERNAL;
  std::string message = avm_context_message(ctx);
  return avm_fail(ctx, st, "%s: %s", path, message.c_str());
}

// AVM_ERR_IO unless path names an existing regular file we may read.
inline AvmStatus check_readable_file(AvmContext* ctx, const char* path) {
  struct stat sb;
  if (stat(path, &sb) != 0) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  if (S_ISDIR(sb.st_mode)) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: is a directory, expected a file", path);
  if (access(path, R_OK) != 0) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  return AVM_OK;
}

// Runs a configured VTK writer on a temporary file beside path, flushes it to disk and
// renames it into place; on any failure the temporary file is removed and path untouched.
template <class Writer>
AvmStatus write_atomically(AvmContext* ctx, const char* path, Writer* writer, const VtkMessages& messages) {
  char temp[4096];
  AvmStatus st = avm_make_temp_path(ctx, path, temp, sizeof temp);
  if (st != AVM_OK) return st;
  writer->SetFileName(temp);
  bool ok = true;
  if constexpr (std::is_void_v<decltype(writer->Write())>) writer->Write();  // vtkImageWriter
  else ok = writer->Write() != 0;
  if (!ok || messages.has_error() || writer->GetErrorCode() != 0) {
    unlink(temp);
    return avm_fail(ctx, AVM_ERR_IO, "%s: cannot write: %s", path, messages.describe("the VTK writer failed").c_str());
  }
  int fd = open(temp, O_RDONLY | O_CLOEXEC);
  if (fd < 0 || fsync(fd) != 0) {
    int err = errno;
    if (fd >= 0) close(fd);
    unlink(temp);
    return avm_fail(ctx, AVM_ERR_IO, "%s: cannot flush the written file: %s", path, strerror(err));
  }
  close(fd);
  return avm_commit_temp(ctx, temp, path);
}

// Runs body (returning AvmStatus) so that no C++ exception crosses the C boundary, and
// clears the context when it succeeds.
// A reader passes reading = true: an allocation that fails there is mostly a corrupt size
// field, and the message says so.
template <class Body>
AvmStatus guarded(AvmContext* ctx, const char* path, Body&& body, bool reading = false) {
  AvmStatus st;
  try {
    st = body();
  } catch (const std::bad_alloc&) {
    st = avm_fail(ctx, AVM_ERR_NO_MEMORY, reading ? "%s: out of memory while reading it (a corrupt size field?)"
                                                  : "%s: out of memory", path);
  } catch (const std::exception& e) {
    st = avm_fail(ctx, AVM_ERR_INTERNAL, "%s: unexpected failure: %s", path, e.what());
  } catch (...) {
    st = avm_fail(ctx, AVM_ERR_INTERNAL, "%s: unexpected failure", path);
  }
  if (st == AVM_OK) avm_context_clear(ctx);
  return st;
}

}  // namespace avm_vtk

#endif
