// A module-panel section with a clickable header that shows or hides its content (as Slicer's
// ctkCollapsibleButton does).
#pragma once

#include <QToolButton>
#include <QWidget>

namespace avm {

class CollapsibleSection : public QWidget {
  Q_OBJECT
 public:
  CollapsibleSection(const QString& title, QWidget* content, bool expanded, QWidget* parent = nullptr);
  void setExpanded(bool expanded);
  bool isExpanded() const { return header_->isChecked(); }
  QToolButton* header() const { return header_; }

 private:
  QToolButton* header_;
  QWidget* content_;
};

}  // namespace avm
