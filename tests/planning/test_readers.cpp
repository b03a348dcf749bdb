// SPDX-License-Identifier: GPL-2.0-or-later
// Readers and writers on the real packaged scans and on every kind of bad input.
#include <gtest/gtest.h>

#include <limits>

#include <cstring>
#include <filesystem>
#include <random>

#include "planning/case/image_io.h"
#include "tests/support/test_data.h"

using namespace trephine;
using namespace trephine::test;
namespace fs = std::filesystem;

namespace {

/// Expects `fn` to throw trephine::Error whose message contains every one of `parts`.
template <class Fn> void expectError(Fn&& fn, std::initializer_list<std::string> parts) {
    try {
        fn();
        ADD_FAILURE() << "expected an error";
    } catch (const Error& e) {
        const std::string msg = e.what();
        for (const std::string& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
    } catch (const std::exception& e) {
        ADD_FAILURE() << "threw a non-trephine exception: " << e.what();
    }
}

Image obliqueTestImage(PixelType t) {
    ImageGeometry g;
    g.dims = {17, 13, 11};
    g.spacing = {0.8, 1.1, 2.5};
    g.origin = {-12.5, 33.25, 7.0};
    const double c = std::cos(0.4), s = std::sin(0.4);
    g.direction = directionFromColumns({c, s, 0}, {-s, c, 0}, {0, 0, -1}); // oblique and flipped
    Image im(g, t, Modality::CT);
    std::mt19937 rng(5);
    std::visit([&](auto& v) {
        for (auto& x : v) x = static_cast<std::decay_t<decltype(x)>>(rng() % 200);
    }, im.buffer());
    return im;
}

} // namespace

TEST(RealScans, CraniumCtGeometryAndRange) {
    LoadedImage ct = readImage(kCraniumInv3);
    const ImageGeometry& g = ct.image.geometry();
    EXPECT_EQ(g.dims, glm::ivec3(256, 256, 108));
    EXPECT_NEAR(g.spacing.x, 0.957, 1e-3);
    EXPECT_NEAR(g.spacing.y, 0.957, 1e-3);
    EXPECT_NEAR(g.spacing.z, 1.5, 1e-9);
    EXPECT_EQ(ct.image.pixelType(), PixelType::Int16);
    EXPECT_EQ(ct.image.modality(), Modality::CT);
    // The header states −1024..3033 HU; the voxels themselves reach 2986 (the brightest voxels
    // of the original series lie outside this slab).
    ASSERT_TRUE(ct.meta.statedRange);
    EXPECT_EQ(ct.meta.statedRange->first, -1024);
    EXPECT_EQ(ct.meta.statedRange->second, 3033);
    auto [lo, hi] = ct.image.valueRange();
    EXPECT_EQ(lo, -1024);
    EXPECT_GE(hi, 2900);
    EXPECT_LE(hi, 3033);
    // Frame: j runs toward anterior, k toward superior (shared/DATA.md), x toward patient left.
    EXPECT_NEAR(g.direction[1].y, -1.0, 1e-12);
    EXPECT_NEAR(g.direction[2].z, 1.0, 1e-12);
    EXPECT_NEAR(g.direction[0].x, 1.0, 1e-12);
    EXPECT_NEAR(glm::length(g.centre()), 0.0, 1e-6);
}

TEST(RealScans, CraniumNoseIsAnteriorAndVertexSuperior) {
    // Checks the stated frame on the anatomy. The nose is a midline protrusion: in the lower
    // slices, tissue on the midline reaches well further anterior (−y in LPS) than 20 mm to
    // either side; and the top of the slab (superior, the vertex) is narrower than its middle.
    LoadedImage ct = readImage(kCraniumInv3);
    const Image& im = ct.image;
    const ImageGeometry& g = im.geometry();
    auto mostAnterior = [&](double x, double z) {
        double best = 1e9;
        for (double y = -130; y <= 130; y += 0.5)
            if (im.samplePatient({x, y, z}, -1024) > -300) best = std::min(best, y);
        return best;
    };
    const double z = g.indexToPatient({0, 0, 25}).z;
    const double mid = mostAnterior(0.0, z);
    const double side = std::min(mostAnterior(-20.0, z), mostAnterior(20.0, z));
    EXPECT_LT(mid, side - 10.0) << "midline anterior extent " << mid << " mm vs sides " << side << " mm";
    auto area = [&](int k) {
        int n = 0;
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i) n += im.at(i, j, k) > -300 ? 1 : 0;
        return n;
    };
    EXPECT_LT(area(g.dims.z - 3), area(g.dims.z / 2) / 2); // the vertex is the narrow end
}

TEST(RealScans, ColinMriGeometry) {
    LoadedImage mri = readImage(kColinT1);
    const ImageGeometry& g = mri.image.geometry();
    EXPECT_EQ(g.dims, glm::ivec3(181, 217, 181));
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(g.spacing[a], 1.0, 1e-6);
    EXPECT_EQ(mri.meta.format, "nifti");
    // ITK reports NIfTI in LPS: the RAS x axis of the file becomes −x here.
    EXPECT_NEAR(g.direction[0].x, -1.0, 1e-6);
    LoadedImage bet = readImage(kColinBet);
    EXPECT_TRUE(bet.image.geometry().sameGrid(g));
}

TEST(ImageIo, NrrdAndMhaRoundTripKeepsObliqueGeometryAndPixels) {
    const std::string dir = scratchDir("roundtrip");
    for (PixelType t : {PixelType::Int16, PixelType::UInt8, PixelType::Float32, PixelType::UInt16}) {
        const Image im = obliqueTestImage(t);
        for (const char* ext : {".nrrd", ".mha"}) {
            const std::string path = dir + "/im_" + toString(t) + ext;
            writeImage(im, path);
            LoadedImage back = readImage(path);
            EXPECT_TRUE(back.image.geometry().sameGrid(im.geometry(), 1e-5)) << path;
            ASSERT_EQ(back.image.pixelType(), t) << path;
            EXPECT_EQ(std::memcmp(back.image.data(), im.data(), im.byteSize()), 0) << path;
        }
    }
    // No temporary files are left behind.
    for (const auto& e : fs::directory_iterator(dir))
        EXPECT_EQ(e.path().filename().string().rfind(".tmp-", 0), std::string::npos) << e.path();
}

TEST(ImageIo, DicomSeriesRoundTripAndSeriesSelection) {
    const std::string dir = scratchDir("dicom");
    Image a = obliqueTestImage(PixelType::Int16);
    // DICOM slices are planes of i, j; keep the slice normal along k (a proper right/left-handed
    // stack as a scanner writes it).
    writeDicomSeries(a, dir + "/one", "1.2.826.0.1.3680043.8.498.1", "first");
    LoadedImage r = readImage(dir + "/one");
    EXPECT_EQ(r.meta.format, "dicom");
    EXPECT_EQ(r.image.geometry().dims, a.geometry().dims);
    ASSERT_EQ(r.image.pixelType(), PixelType::Int16);
    // A DICOM reader orders slices along the normal of the slice plane, so the stack may come
    // back reversed; the *physical* image must be the same: every voxel of the original is found
    // at its patient position in what was read.
    const ImageGeometry& ga = a.geometry();
    int mismatches = 0;
    for (int k = 0; k < ga.dims.z; ++k)
        for (int j = 0; j < ga.dims.y; ++j)
            for (int i = 0; i < ga.dims.x; ++i) {
                const glm::dvec3 q = r.image.geometry().patientToIndex(ga.indexToPatient({i, j, k}));
                const glm::ivec3 n(glm::round(q));
                if (glm::length(q - glm::dvec3(n)) > 1e-3 || !r.image.geometry().containsIndex(n) ||
                    r.image.at(n.x, n.y, n.z) != a.at(i, j, k))
                    ++mismatches;
            }
    EXPECT_EQ(mismatches, 0);
    EXPECT_NEAR(r.image.geometry().spacing.z, 2.5, 1e-3);

    // Two series in one folder: an error that lists both; choosing one by UID works.
    writeDicomSeries(a, dir + "/two", "1.2.826.0.1.3680043.8.498.11", "first");
    writeDicomSeries(obliqueTestImage(PixelType::Int16), dir + "/two", "1.2.826.0.1.3680043.8.498.22", "second");
    expectError([&] { readImage(dir + "/two"); },
                {dir + "/two", "2 DICOM series", "1.2.826.0.1.3680043.8.498.11", "1.2.826.0.1.3680043.8.498.22"});
    LoadedImage chosen = readDicomSeries(dir + "/two", "1.2.826.0.1.3680043.8.498.22");
    EXPECT_EQ(chosen.meta.seriesUid, "1.2.826.0.1.3680043.8.498.22");
    expectError([&] { readDicomSeries(dir + "/two", "9.9.9"); }, {"no DICOM series with UID 9.9.9"});
    const std::string oneFile = fs::directory_iterator(dir + "/two")->path().string();
    expectError([&] { readImage(oneFile); }, {"single DICOM file"});
    fs::create_directories(dir + "/empty");
    expectError([&] { readImage(dir + "/empty"); }, {dir + "/empty", "no DICOM series"});
}

TEST(BadInput, MissingEmptyAndUnknownFiles) {
    const std::string dir = scratchDir("bad1");
    expectError([&] { readImage(dir + "/nope.nii.gz"); }, {dir + "/nope.nii.gz", "not found"});
    writeFile(dir + "/empty.nrrd", "");
    expectError([&] { readImage(dir + "/empty.nrrd"); }, {"empty.nrrd", "empty"});
    writeFile(dir + "/scan.xyz", "hello");
    expectError([&] { readImage(dir + "/scan.xyz"); }, {"scan.xyz", "unknown file type"});
    writeFile(dir + "/garbage.nii", std::string(500, 'x'));
    expectError([&] { readImage(dir + "/garbage.nii"); }, {"garbage.nii"});
    writeFile(dir + "/garbage.nrrd", "NRRD0004\ntype: banana\n\n");
    expectError([&] { readImage(dir + "/garbage.nrrd"); }, {"garbage.nrrd"});
}

TEST(BadInput, TruncatedAndCorruptVolumes) {
    const std::string dir = scratchDir("bad2");
    const Image im = obliqueTestImage(PixelType::Int16);
    writeImage(im, dir + "/ok.mha", false);
    const std::string bytes = readFile(dir + "/ok.mha");
    writeFile(dir + "/truncated.mha", bytes.substr(0, bytes.size() - 1000));
    expectError([&] { readImage(dir + "/truncated.mha"); }, {"truncated.mha"});
    writeImage(im, dir + "/ok.nrrd", true);
    const std::string nb = readFile(dir + "/ok.nrrd");
    writeFile(dir + "/truncated.nrrd", nb.substr(0, nb.size() / 2));
    expectError([&] { readImage(dir + "/truncated.nrrd"); }, {"truncated.nrrd"});
}

TEST(BadInput, UnsupportedPixelTypesAndDimensions) {
    const std::string dir = scratchDir("bad3");
    // An RGB MetaImage: three components per voxel.
    writeFile(dir + "/rgb.mhd",
              "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_UCHAR\n"
              "ElementNumberOfChannels = 3\nElementDataFile = rgb.raw\n");
    writeFile(dir + "/rgb.raw", std::string(4 * 4 * 4 * 3, '\x10'));
    expectError([&] { readImage(dir + "/rgb.mhd"); }, {"rgb.mhd", "unsupported pixel type", "3 components"});
    // A double-precision volume.
    writeFile(dir + "/d.mhd", "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_DOUBLE\nElementDataFile = d.raw\n");
    writeFile(dir + "/d.raw", std::string(64, '\0'));
    expectError([&] { readImage(dir + "/d.mhd"); }, {"d.mhd", "unsupported pixel type", "double"});
    // A 2D image.
    writeFile(dir + "/flat.mhd", "ObjectType = Image\nNDims = 2\nDimSize = 4 4\nElementType = MET_UCHAR\nElementDataFile = flat.raw\n");
    writeFile(dir + "/flat.raw", std::string(16, '\0'));
    expectError([&] { readImage(dir + "/flat.mhd"); }, {"flat.mhd", "2D image"});
    // Zero-size dimension.
    writeFile(dir + "/zero.mhd", "ObjectType = Image\nNDims = 3\nDimSize = 4 0 4\nElementType = MET_UCHAR\nElementDataFile = zero.raw\n");
    writeFile(dir + "/zero.raw", "");
    expectError([&] { readImage(dir + "/zero.mhd"); }, {"zero.mhd"});
}

TEST(BadInput, Inv3ArchivesOfEveryKindOfBroken) {
    const std::string dir = scratchDir("inv3");
    const std::string good(std::size_t(4 * 5 * 6 * 2), '\x01');
    writeTarGz(dir + "/ok.inv3", {{"main.plist", inv3Plist("int16", 4, 5, 6)}, {"matrix.dat", good}});
    LoadedImage ok = readImage(dir + "/ok.inv3");
    EXPECT_EQ(ok.image.geometry().dims, glm::ivec3(6, 5, 4));
    EXPECT_EQ(ok.image.at(0, 0, 0), 257); // 0x0101 little endian

    // Truncated archive: cut the gzip stream in the middle.
    const std::string bytes = readFile(dir + "/ok.inv3");
    writeTarGz(dir + "/big.inv3", {{"main.plist", inv3Plist("int16", 40, 50, 60)},
                                   {"matrix.dat", std::string(std::size_t(40 * 50 * 60 * 2), '\x07')}});
    const std::string big = readFile(dir + "/big.inv3");
    writeFile(dir + "/truncated.inv3", big.substr(0, big.size() / 2));
    expectError([&] { readImage(dir + "/truncated.inv3"); }, {"truncated.inv3", "truncated"});
    // Not an archive at all.
    writeFile(dir + "/corrupt.inv3", std::string(1000, '\x42'));
    expectError([&] { readImage(dir + "/corrupt.inv3"); }, {"corrupt.inv3"});
    // Garbage after a valid gzip header.
    writeFile(dir + "/badgz.inv3", bytes.substr(0, 12) + std::string(200, '\x55'));
    expectError([&] { readImage(dir + "/badgz.inv3"); }, {"badgz.inv3"});
    // No main.plist.
    writeTarGz(dir + "/noplist.inv3", {{"matrix.dat", good}});
    expectError([&] { readImage(dir + "/noplist.inv3"); }, {"noplist.inv3", "no main.plist"});
    // Malformed plist XML.
    writeTarGz(dir + "/badxml.inv3", {{"main.plist", "<plist><dict><key>x</dict>"}, {"matrix.dat", good}});
    expectError([&] { readImage(dir + "/badxml.inv3"); }, {"badxml.inv3", "plist"});
    // Data size does not match the shape.
    writeTarGz(dir + "/mismatch.inv3", {{"main.plist", inv3Plist("int16", 4, 5, 7)}, {"matrix.dat", good}});
    expectError([&] { readImage(dir + "/mismatch.inv3"); }, {"mismatch.inv3", "matrix.dat holds 240 bytes", "needs 280"});
    // Zero and absurd dimensions.
    writeTarGz(dir + "/zero.inv3", {{"main.plist", inv3Plist("int16", 0, 5, 6)}, {"matrix.dat", ""}});
    expectError([&] { readImage(dir + "/zero.inv3"); }, {"zero.inv3", "zero"});
    writeTarGz(dir + "/absurd.inv3", {{"main.plist", inv3Plist("int16", 100000, 100000, 6)}, {"matrix.dat", good}});
    expectError([&] { readImage(dir + "/absurd.inv3"); }, {"absurd.inv3", "absurd"});
    // Unsupported pixel type.
    writeTarGz(dir + "/complex.inv3", {{"main.plist", inv3Plist("complex64", 4, 5, 6)}, {"matrix.dat", good}});
    expectError([&] { readImage(dir + "/complex.inv3"); }, {"complex.inv3", "unsupported pixel type 'complex64'"});
    // Bad spacing.
    writeTarGz(dir + "/spacing.inv3", {{"main.plist", inv3Plist("int16", 4, 5, 6, 1.0, 0.0, 1.0)}, {"matrix.dat", good}});
    expectError([&] { readImage(dir + "/spacing.inv3"); }, {"spacing.inv3", "spacing"});
    // The plist names a data file the archive lacks.
    writeTarGz(dir + "/nodata.inv3", {{"main.plist", inv3Plist("int16", 4, 5, 6, 1, 1, 1, "other.dat")}, {"matrix.dat", good}});
    expectError([&] { readImage(dir + "/nodata.inv3"); }, {"nodata.inv3", "other.dat"});
    // A folder where a file is expected.
    fs::create_directories(dir + "/folder.inv3");
    expectError([&] { readInv3(dir + "/folder.inv3"); }, {"folder.inv3", "folder"});
}

TEST(ImageIo, WritingIntoAMissingFolderFailsCleanly) {
    const Image im = obliqueTestImage(PixelType::Int16);
    expectError([&] { writeImage(im, "/nonexistent-folder-xyz/a.nrrd"); }, {"/nonexistent-folder-xyz/a.nrrd", "does not exist"});
    expectError([&] { writeImage(im, scratchDir("w") + "/a.png"); }, {"a.png", ".nrrd or .mha"});
}

TEST(ReaderRegressions, InputsTheFuzzersFoundAreRejectedWithClearErrors) {
    // Each of these once crashed, hung or leaked (fuzz/corpus/<target>/regression-*); the ITK
    // ones carry the fuzz target's format byte first, stripped here.
    const std::string corpus = std::string(TREPHINE_SOURCE_DIR) + "/fuzz/corpus/";
    const std::string dir = scratchDir("fuzz-regressions");
    auto strip = [&](const std::string& from, const std::string& to) {
        const std::string bytes = readFile(corpus + from);
        writeFile(dir + "/" + to, bytes.substr(1));
        return dir + "/" + to;
    };
    // libarchive gives no message for an input it cannot classify: was a null string → crash.
    expectError([&] { readImage(corpus + "fuzz_inv3/regression-inv3_no_error_string.inv3"); },
                {"regression-inv3_no_error_string.inv3", "InVesalius"});
    // A MetaImage header line without '=': ITK's MetaIO looped forever on it.
    const std::string hang = strip("fuzz_itk_image/regression-mha_metaio_hang.bin", "hang.mha");
    expectError([&] { readImage(hang); }, {"hang.mha", "malformed MetaImage header"});
    // A NIfTI sform holding 1e27 and denormals: ITK's SVD of it never ended.
    const std::string sform = strip("fuzz_itk_image/regression-nii_implausible_sform_hang.bin", "sform.nii");
    expectError([&] { readImage(sform); }, {"sform.nii", "implausible sform"});
    // NaN in the orientation, the same hang.
    {
        std::string bytes = readFile(corpus + "fuzz_itk_image/regression-nii_implausible_sform_hang.bin").substr(1);
        const float nanF = std::numeric_limits<float>::quiet_NaN();
        std::memcpy(&bytes[280], &nanF, 4);
        writeFile(dir + "/nan.nii", bytes);
        expectError([&] { readImage(dir + "/nan.nii"); }, {"nan.nii", "NaN"});
    }
    // A MetaImage whose data file does not match: MetaIO leaks (suppressed, fuzz/lsan.supp) and
    // we report the file.
    const std::string leak = strip("fuzz_itk_image/regression-mha_bad_datafile.bin", "leak.mha");
    expectError([&] { readImage(leak); }, {"leak.mha"});
}
