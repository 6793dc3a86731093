#include "CollapsibleSection.h"

#include <QVBoxLayout>

namespace avm {

CollapsibleSection::CollapsibleSection(const QString& title, QWidget* content, bool expanded, QWidget* parent)
    : QWidget(parent), header_(new QToolButton(this)), content_(content) {
  header_->setText(title);
  header_->setObjectName("section_" + title);
  header_->setCheckable(true);
  header_->setToolButtonStyle(Qt::ToolButtonTextBesideIcon);
  header_->setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Fixed);
  header_->setStyleSheet("QToolButton { font-weight: bold; text-align: left; }");
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 2, 0, 2);
  layout->addWidget(header_);
  layout->addWidget(content_);
  connect(header_, &QToolButton::toggled, this, &CollapsibleSection::setExpanded);
  setExpanded(expanded);
}

void CollapsibleSection::setExpanded(bool expanded) {
  header_->blockSignals(true);
  header_->setChecked(expanded);
  header_->blockSignals(false);
  header_->setArrowType(expanded ? Qt::DownArrow : Qt::RightArrow);
  content_->setVisible(expanded);
}

}  // namespace avm
