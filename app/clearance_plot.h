// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The along-trajectory dock's clearance plot: the selected path's clearance to each structure
/// at risk over depth (tool radius subtracted), the margin, the closest approach and the depth
/// the probe's-eye view shows.
#include <optional>

#include <QWidget>

#include "planning/risk/risk.h"

namespace trephine::app {

class ClearancePlot : public QWidget {
  public:
    explicit ClearancePlot(QWidget* parent = nullptr);
    /// No profile: the plot says why (`why`, e.g. "no structures at risk in this case").
    void setProfile(std::optional<risk::ClearanceProfile> profile, double marginMm, double depthMm, const QString& why = {});
    const std::optional<risk::ClearanceProfile>& profile() const { return m_profile; }
    QSize sizeHint() const override { return {300, 150}; }

  protected:
    void paintEvent(QPaintEvent*) override;

  private:
    std::optional<risk::ClearanceProfile> m_profile;
    double m_margin = 3.0, m_depth = -1.0;
    QString m_why;
};

} // namespace trephine::app
