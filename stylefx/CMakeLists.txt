# SPDX-License-Identifier: GPL-2.0-or-later
# The style designer (lit-sphere styles) lands with its own issue.
