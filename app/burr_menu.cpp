// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/burr_menu.h"

#include <cmath>

#include <QPainter>
#include <QPainterPath>

namespace trephine::app {

namespace {
constexpr int kSize = 360;
constexpr double kOuter = 170, kInner = 70;
} // namespace

BurrMenu::BurrMenu(QWidget* parent) : QWidget(parent) {
    setObjectName("burrMenu");
    setAttribute(Qt::WA_TransparentForMouseEvents); // the view owns the mouse; it forwards
    resize(kSize, kSize);
    hide();
}

void BurrMenu::setBurrs(const std::vector<std::string>& names) {
    m_names = names;
    update();
}

void BurrMenu::open(int current) {
    setSelected(current);
    m_twistAcc = 0;
    if (parentWidget()) move((parentWidget()->width() - width()) / 2, (parentWidget()->height() - height()) / 2);
    show();
    raise();
}

void BurrMenu::close() { hide(); }

void BurrMenu::setSelected(int i) {
    const int n = int(m_names.size());
    if (n == 0) return;
    m_selected = ((i % n) + n) % n;
    update();
}

void BurrMenu::step(int steps) { setSelected(m_selected + steps); }

void BurrMenu::twist(double rate, double dt) {
    if (std::abs(rate) < 0.08) return; // the cap at rest
    m_twistAcc += rate * dt * 4.0;
    while (m_twistAcc >= 1.0) {
        step(1);
        m_twistAcc -= 1.0;
    }
    while (m_twistAcc <= -1.0) {
        step(-1);
        m_twistAcc += 1.0;
    }
}

void BurrMenu::pointAt(const QPoint& pos) {
    const int n = int(m_names.size());
    if (n == 0) return;
    const QPointF d = QPointF(pos) - QPointF(width() / 2.0, height() / 2.0);
    if (std::hypot(d.x(), d.y()) < 0.5 * kInner) return; // the hub: no change
    // Wedge 0 is at the top, the others clockwise (screen y down).
    double a = std::atan2(d.x(), -d.y());
    if (a < 0) a += 2 * M_PI;
    setSelected(int(std::floor(a / (2 * M_PI) * n + 0.5)) % n);
}

void BurrMenu::paintEvent(QPaintEvent*) {
    const int n = int(m_names.size());
    if (n == 0) return;
    QPainter p(this);
    p.setRenderHint(QPainter::Antialiasing);
    const QPointF c(width() / 2.0, height() / 2.0);
    const double wedge = 360.0 / n;
    for (int i = 0; i < n; ++i) {
        // Qt angles: degrees counter-clockwise from 3 o'clock; wedge i is centred clockwise from 12.
        const double mid = 90.0 - i * wedge;
        QPainterPath path;
        const QRectF outer(c.x() - kOuter, c.y() - kOuter, 2 * kOuter, 2 * kOuter);
        const QRectF inner(c.x() - kInner, c.y() - kInner, 2 * kInner, 2 * kInner);
        path.arcMoveTo(outer, mid - wedge / 2 + 1);
        path.arcTo(outer, mid - wedge / 2 + 1, wedge - 2);
        path.arcTo(inner, mid + wedge / 2 - 1, -(wedge - 2));
        path.closeSubpath();
        const bool sel = i == m_selected;
        p.setPen(QPen(sel ? QColor(255, 196, 80) : QColor(120, 130, 145), sel ? 3 : 1));
        p.setBrush(sel ? QColor(70, 58, 30, 230) : QColor(16, 20, 26, 200));
        p.drawPath(path);
        const double r = 0.5 * (kOuter + kInner), rad = mid * M_PI / 180.0;
        const QPointF at(c.x() + r * std::cos(rad), c.y() - r * std::sin(rad));
        p.setPen(sel ? QColor(255, 230, 170) : QColor(220, 226, 232));
        QFont f = p.font();
        f.setPointSizeF(sel ? 10.5 : 9.0);
        f.setBold(sel);
        p.setFont(f);
        QString label = QString::fromStdString(m_names[std::size_t(i)]);
        if (const int sp = int(label.indexOf(' ')); sp > 0) label[sp] = '\n'; // "Round" over "6 mm"
        p.drawText(QRectF(at.x() - 50, at.y() - 26, 100, 52), Qt::AlignCenter, label);
    }
    p.setPen(QColor(230, 235, 240));
    p.setBrush(QColor(10, 12, 16, 220));
    p.drawEllipse(c, kInner - 8, kInner - 8);
    QFont f = p.font();
    f.setPointSizeF(9.0);
    f.setBold(false);
    p.setFont(f);
    p.drawText(QRectF(c.x() - 60, c.y() - 30, 120, 60), Qt::AlignCenter, "twist or wheel\nrelease / click\nto choose");
}

} // namespace trephine::app
