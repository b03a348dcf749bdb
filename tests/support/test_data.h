// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
#include <functional>
/// Builders of test inputs: InVesalius archives (good and broken), scratch folders, the paths of
/// the packaged real scans and of the default case the ctest fixture builds.
#include <string>
#include <vector>

namespace trephine::test {

/// A fresh empty folder under the test's temporary root (removed at exit by the test runner's
/// TMPDIR, or left for inspection).
std::string scratchDir(const std::string& name);

struct TarEntry {
    std::string name;
    std::string data;
};
/// Writes a gzip-compressed tar of `entries` to `path` (as InVesalius does).
void writeTarGz(const std::string& path, const std::vector<TarEntry>& entries);

/// A minimal InVesalius main.plist for a matrix of `shape` ([slices, rows, columns]).
std::string inv3Plist(const std::string& dtype, int slices, int rows, int cols, double sx = 1.0,
                      double sy = 1.0, double sz = 1.5, const std::string& filename = "matrix.dat");

/// The packaged real scans (shared/DATA.md).
inline const std::string kCraniumInv3 = "/usr/share/doc/invesalius-examples/examples/Cranium.inv3";
inline const std::string kColinT1 = "/usr/share/mricron/templates/ch2.nii.gz";
inline const std::string kColinBet = "/usr/share/mricron/templates/ch2bet.nii.gz";

/// The default case built by the ctest fixture (env TREPHINE_TEST_CASE).
std::string defaultCaseDir();

/// Reads a whole file.
std::string readFile(const std::string& path);
void writeFile(const std::string& path, const std::string& data);

/// The message of the trephine::Error `f` throws, or "" when it throws none.
std::string errorOf(const std::function<void()>& f);

} // namespace trephine::test
