# SPDX-License-Identifier: GPL-2.0-or-later
# Training: a session's metrics from its recording, scores against the case's reference, the HTML
# report with pictures, and the trainee's history (no Qt, VTK or ITK).
add_library(trephine_training STATIC metrics.cpp score.cpp history.cpp report_html.cpp)
target_include_directories(trephine_training PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_training PUBLIC trephine_session PRIVATE nlohmann_json::nlohmann_json)
trephine_warnings(trephine_training)
