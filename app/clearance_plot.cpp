// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/clearance_plot.h"

#include <algorithm>
#include <cmath>

#include <QPainter>
#include <QPainterPath>

namespace trephine::app {

ClearancePlot::ClearancePlot(QWidget* parent) : QWidget(parent) {
    setMinimumHeight(120);
    setObjectName("clearancePlot");
}

void ClearancePlot::setProfile(std::optional<risk::ClearanceProfile> profile, double marginMm, double depthMm, const QString& why) {
    m_profile = std::move(profile);
    m_margin = marginMm;
    m_depth = depthMm;
    m_why = why;
    update();
}

void ClearancePlot::paintEvent(QPaintEvent*) {
    QPainter p(this);
    p.setRenderHint(QPainter::Antialiasing);
    p.fillRect(rect(), QColor(24, 26, 32));
    p.setPen(QColor(200, 200, 200));
    if (!m_profile || m_profile->depthMm.size() < 2) {
        p.drawText(rect().adjusted(6, 6, -6, -6), Qt::AlignCenter | Qt::TextWordWrap,
                   m_why.isEmpty() ? QString("Clearance: no trajectory") : m_why);
        return;
    }
    const risk::ClearanceProfile& pr = *m_profile;
    const QRectF area = QRectF(rect()).adjusted(34, 18, -8, -22);
    const double len = pr.depthMm.back();
    const double yLo = -3.0, yHi = std::max(15.0, 3.0 * m_margin);
    auto X = [&](double d) { return area.left() + area.width() * d / len; };
    auto Y = [&](double c) { return area.bottom() - area.height() * (std::clamp(c, yLo, yHi) - yLo) / (yHi - yLo); };
    // Axes, zero and the margin.
    p.setPen(QColor(90, 90, 100));
    p.drawRect(area);
    p.setPen(QPen(QColor(255, 80, 80), 1, Qt::SolidLine));
    p.drawLine(QPointF(area.left(), Y(0)), QPointF(area.right(), Y(0)));
    p.setPen(QPen(QColor(255, 220, 60), 1, Qt::DashLine));
    p.drawLine(QPointF(area.left(), Y(m_margin)), QPointF(area.right(), Y(m_margin)));
    p.setPen(QColor(170, 170, 170));
    QFont f = p.font();
    f.setPointSizeF(std::max(6.0, f.pointSizeF() - 1.5));
    p.setFont(f);
    for (double c : {0.0, m_margin, yHi}) p.drawText(QRectF(0, Y(c) - 7, 30, 14), Qt::AlignRight | Qt::AlignVCenter, QString::number(c, 'f', 0));
    p.drawText(QRectF(area.left(), area.bottom() + 2, area.width(), 16), Qt::AlignCenter,
               QString("depth from entry (0 - %1 mm); clearance mm, tool %2 mm").arg(len, 0, 'f', 0).arg(2 * pr.toolRadiusMm, 0, 'f', 1));
    // One line per structure.
    const QColor colours[] = {QColor(120, 200, 255), QColor(190, 140, 255), QColor(120, 230, 160), QColor(255, 170, 90)};
    QString legend;
    for (std::size_t s = 0; s < pr.names.size(); ++s) {
        const QColor c = colours[s % 4];
        QPainterPath path;
        for (std::size_t i = 0; i < pr.depthMm.size(); ++i) {
            const QPointF q(X(pr.depthMm[i]), Y(double(pr.clearanceMm[s][i])));
            if (i == 0) path.moveTo(q);
            else path.lineTo(q);
        }
        p.setPen(QPen(c, 1.6));
        p.drawPath(path);
        const risk::ClosestApproach& m = pr.minima[s];
        p.setBrush(c);
        p.drawEllipse(QPointF(X(m.depthMm), Y(m.clearanceMm)), 3, 3);
        p.setBrush(Qt::NoBrush);
        legend += QString("%1%2 %3 mm at %4").arg(s ? "   " : "").arg(QString::fromStdString(pr.names[s])).arg(m.clearanceMm, 0, 'f', 1).arg(m.depthMm, 0, 'f', 0);
    }
    p.setPen(QColor(220, 220, 220));
    p.drawText(QRectF(area.left(), 1, area.width(), 16), Qt::AlignLeft | Qt::AlignVCenter, legend);
    // The depth the probe's-eye view shows.
    if (m_depth >= 0) {
        p.setPen(QPen(QColor(255, 255, 255, 160), 1, Qt::DotLine));
        p.drawLine(QPointF(X(m_depth), area.top()), QPointF(X(m_depth), area.bottom()));
    }
}

} // namespace trephine::app
