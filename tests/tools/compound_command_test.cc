#include <gtest/gtest.h>

#include "engine/io/metaimage.h"
#include "tests/support/shared_data.h"
#include "tests/support/temp_dir.h"
#include "tests/tools/run_command.h"

namespace skinmap {
namespace {

using testing::run_skinmap;

TEST(SkinmapCompound, PlusSequenceGivesPlusGrid) {
  SKINMAP_REQUIRE_SHARED_DATA(plus, "plus");
  testing::TempDir dir;
  const auto r = run_skinmap({"--json", "compound", "--plus", (plus / "sequences/SpinePhantomFreehand.igs.mha").string(),
                              "--plus-config",
                              (plus / "configs/PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_LN_MAXI.xml").string(),
                              "--out", (dir / "v.mha").string(), "--nrrd", (dir / "v.nrrd").string(), "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"dims\":[147,106,105]"), std::string::npos) << r.out;
  const Volume8 v = read_volume_mha(dir / "v.mha");
  EXPECT_EQ(v.dims[2], 105);
  EXPECT_TRUE(std::filesystem::exists(dir / "v.nrrd"));
}

TEST(SkinmapCompound, WritesVtiAndSeededSurface) {
  SKINMAP_REQUIRE_SHARED_DATA(plus, "plus");
  testing::TempDir dir;
  const auto r = run_skinmap(
      {"--json", "compound", "--plus", (plus / "sequences/SpinePhantomFreehand.igs.mha").string(), "--plus-config",
       (plus / "configs/PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_LN_MAXI.xml").string(), "--out",
       (dir / "v.mha").string(), "--vti", (dir / "v.vti").string(), "--surface-stl", (dir / "s.stl").string(),
       "--surface-vtp", (dir / "s.vtp").string(), "--threshold", "60", "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"surface_volume_ml\":"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("\"surface_volume_ml\":null"), std::string::npos) << r.out;
  for (const char* name : {"v.vti", "s.stl", "s.vtp"}) {
    ASSERT_TRUE(std::filesystem::exists(dir / name)) << name;
    EXPECT_GT(std::filesystem::file_size(dir / name), 1000u) << name;
  }
  // A surface needs a threshold; a seed must be three numbers.
  EXPECT_EQ(run_skinmap({"compound", "--plus", "a.mha", "--plus-config", "c.xml", "--out", "x.mha", "--surface-stl",
                         "s.stl"}).exit_code, 2);
  EXPECT_EQ(run_skinmap({"compound", "--plus", "a.mha", "--plus-config", "c.xml", "--out", "x.mha", "--surface-stl",
                         "s.stl", "--threshold", "9", "--seed-mm", "1,2"}).exit_code, 2);
}

TEST(SkinmapCompound, UsageErrors) {
  EXPECT_EQ(run_skinmap({"compound", "--out", "/tmp/x.mha"}).exit_code, 2);
  EXPECT_EQ(run_skinmap({"compound", "--plus", "a.mha", "--out", "/tmp/x.mha"}).exit_code, 2);
  EXPECT_EQ(run_skinmap({"compound", "--plus", "a.mha", "--plus-config", "c.xml", "--out", "x.mha", "--interpolation",
                         "cubic"}).exit_code, 2);
  const auto missing = run_skinmap({"compound", "--plus", "/nonexistent.mha", "--plus-config", "/nonexistent.xml",
                                    "--out", "/tmp/x.mha"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("nonexistent.xml"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace skinmap
