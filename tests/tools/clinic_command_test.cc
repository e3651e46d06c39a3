#include <gtest/gtest.h>

#include <regex>

#include "storage/api_token.h"
#include "storage/sqlite_db.h"
#include "tests/support/temp_dir.h"
#include "tests/tools/run_command.h"

namespace skinmap::testing {
namespace {

TEST(ClinicCommand, PrintsOneTokenAndStoresOnlyItsHash) {
  TempDir dir;
  const CommandResult r = run_skinmap({"clinic", "add", "North", "--data", (dir / "data").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::regex_match(r.out, std::regex("smk_[0-9a-f]{64}\n"))) << r.out;
  const std::string token = r.out.substr(0, r.out.size() - 1);
  storage::Database db(dir / "data" / "skinmap.db");
  storage::Statement st = db.prepare("SELECT token_sha256, scopes FROM api_tokens");
  ASSERT_TRUE(st.step());
  EXPECT_EQ(st.text(0), storage::hash_api_token(token));
  EXPECT_EQ(st.text(1), "read write");
  EXPECT_FALSE(st.step());
}

TEST(ClinicCommand, RefusesASecondClinicOfTheSameName) {
  TempDir dir;
  ASSERT_EQ(run_skinmap({"clinic", "add", "North", "--data", (dir / "data").string()}).exit_code, 0);
  const CommandResult again = run_skinmap({"clinic", "add", "North", "--data", (dir / "data").string()});
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_NE(again.err.find("already exists"), std::string::npos) << again.err;
  EXPECT_TRUE(again.out.empty());
}

TEST(ServeCommand, RefusesAnImpossiblePortAsAUsageError) {
  TempDir dir;
  const CommandResult r = run_skinmap({"serve", "--data", (dir / "data").string(), "--port", "70000"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("port"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace skinmap::testing
