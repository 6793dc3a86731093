// The widget class of every VTK view in the viewer (the 3D view and the three slice views).
//
// QVTKOpenGLStereoWidget puts a QVTKOpenGLWindow (a native child window with its own OpenGL
// surface) in a window container: a VTK render swaps that window only, and a change elsewhere
// in the main window (the progress bar during a live fit) is a plain raster repaint of that
// widget. With the QOpenGLWidget-based QVTKOpenGLNativeWidget, Qt composes the whole top-level
// window through OpenGL on every update of any widget in it (20-60 ms per update with software
// OpenGL, measured in Testing/Benchmarks/results/viewer.md).
//
// Consequences: QWidget::grab() does not see the native views (ExportPanel::saveScreenshot
// paints each view's framebuffer into the grabbed image), and the views must not be put in a
// QScrollArea (VTK does not support the container being forced native there).
#pragma once

#include <QVTKOpenGLStereoWidget.h>

namespace avm {
using VtkView = QVTKOpenGLStereoWidget;
}  // namespace avm
