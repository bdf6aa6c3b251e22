// The README's command reference is what the binary prints: every command's --help, in the
// order `stablegrasp --help` lists them (scripts/command_reference.py makes it).

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>

#include "tests/test_util.h"

namespace stablegrasp {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

TEST(CommandReference, TheReadmeMatchesTheBinary) {
  const char* bin = std::getenv("STABLEGRASP_BIN");
  ASSERT_TRUE(bin != nullptr && *bin != '\0') << "STABLEGRASP_BIN is not set (run through ctest)";
  const std::string source = STABLEGRASP_SOURCE_DIR;
  const testing::CliResult r = testing::RunShell(
      "python3 " + source + "/scripts/command_reference.py " + std::string(bin));
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_NE(r.out.find("### `stablegrasp run`"), std::string::npos) << r.out;
  const std::string readme = ReadFile(source + "/README.md");
  const std::string begin = "<!-- BEGIN COMMAND REFERENCE -->\n", end = "<!-- END COMMAND REFERENCE -->";
  const size_t a = readme.find(begin), b = readme.find(end);
  ASSERT_NE(a, std::string::npos);
  ASSERT_NE(b, std::string::npos);
  EXPECT_EQ(readme.substr(a + begin.size(), b - a - begin.size()), r.out)
      << "the README's command reference is stale: scripts/command_reference.sh --update README.md";
}

}  // namespace
}  // namespace stablegrasp
