// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The burr menu of the craniotomy trainer (reference Fig. 5.5): the burrs on a ring around the
/// view's centre, the current one highlighted. It is turned, not pointed at: the SpaceMouse's
/// twist, the mouse wheel, the arrow keys, or the mouse's angle around the centre move the
/// selection; releasing the device's menu button, a click or Enter takes it; Esc keeps the old.
#include <string>
#include <vector>

#include <QWidget>

namespace trephine::app {

class BurrMenu : public QWidget {
    Q_OBJECT
  public:
    explicit BurrMenu(QWidget* parent);
    void setBurrs(const std::vector<std::string>& names);
    /// Shows the menu centred on the parent with `current` selected.
    void open(int current);
    void close();
    bool isOpen() const { return isVisible(); }
    int selected() const { return m_selected; }
    void setSelected(int i);
    /// Turns the selection by `steps` (positive: clockwise).
    void step(int steps);
    /// Integrates a twist rate (−1..1, the device's cap) over `dt` seconds: full twist moves
    /// about four burrs a second.
    void twist(double rate, double dt);
    /// Selects the burr whose wedge holds the direction from the centre to `pos` (widget pixels).
    void pointAt(const QPoint& pos);

  protected:
    void paintEvent(QPaintEvent*) override;

  private:
    std::vector<std::string> m_names;
    int m_selected = 0;
    double m_twistAcc = 0;
};

} // namespace trephine::app
