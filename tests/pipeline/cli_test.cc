// Runs the stablegrasp binary as a user would (path from STABLEGRASP_BIN, set by CMake).

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "datasets/mesh_io.h"
#include "simulation/products.h"
#include "tests/test_util.h"
#include "geometry/primitives.h"

namespace stablegrasp {
namespace {

using testing::RunCli;
using CliRun = testing::CliResult;
CliRun Cli(const std::string& args) { return RunCli(args); }

int Lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

TEST(Cli, PlanWritesTheDocumentedJsonAndFigures) {
  testing::TempDir dir;
  datasets::SaveMesh(dir.File("closure.stl"), simulation::MakeBuiltinProduct("closure"));
  const CliRun r = Cli("plan --mesh " + dir.File("closure.stl") + " --fingers 4 --seed 2 --out " +
                       dir.File("g.json") + " --figure " + dir.File("top.png") +
                       " --wrench-figure " + dir.File("w.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  nlohmann::json j;
  std::ifstream(dir.File("g.json")) >> j;
  for (const char* key : {"units", "fingers", "mu", "cone_edges", "gravity", "center_of_mass",
                          "torque_scale", "contacts", "ssm", "epsilon", "force_closure", "initial",
                          "method", "seed", "evaluations", "generations", "time_ms"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["fingers"], 4);
  EXPECT_EQ(j["seed"], 2);
  EXPECT_EQ(j["contacts"].size(), 4u);
  for (const char* key : {"node", "position", "normal", "cone", "force"})
    EXPECT_TRUE(j["contacts"][0].contains(key)) << key;
  EXPECT_EQ(j["contacts"][0]["cone"].size(), 8u);
  EXPECT_TRUE(j["contacts"][0]["force"].is_number());
  EXPECT_TRUE(std::ifstream(dir.File("top.png")).good());
  EXPECT_TRUE(std::ifstream(dir.File("w.png")).good());
  // Same seed, same contacts.
  ASSERT_EQ(Cli("plan --mesh " + dir.File("closure.stl") + " --fingers 4 --seed 2 --quiet --out " +
                dir.File("h.json"))
                .code,
            0);
  nlohmann::json h;
  std::ifstream(dir.File("h.json")) >> h;
  EXPECT_EQ(h["contacts"], j["contacts"]);
}

TEST(Cli, BadMeshFilesGiveOneLineErrorsAndExitCode3) {
  testing::TempDir dir;
  std::string garbage(2000, 'x');
  for (size_t i = 0; i < garbage.size(); ++i) garbage[i] = static_cast<char>((i * 131u) % 256u);
  const std::string files[] = {dir.File("missing.stl"), dir.Write("empty.stl", ""),
                               dir.Write("garbage.stl", garbage),
                               dir.Write("truncated.off", "OFF\n8 12 0\n0 0 0\n1 0 0\n")};
  for (const auto& f : files) {
    const CliRun r = Cli("plan --mesh " + f);
    EXPECT_EQ(r.code, 3) << f << ": " << r.out;
    EXPECT_EQ(Lines(r.out), 1) << r.out;
    EXPECT_EQ(r.out.rfind("error: ", 0), 0u) << r.out;
  }
}

TEST(Cli, BadParametersAreUsageOrInputErrors) {
  EXPECT_EQ(Cli("plan --product closure --fingers 6").code, 2);
  EXPECT_EQ(Cli("plan --product closure --nodes fem").code, 2);
  EXPECT_EQ(Cli("plan").code, 2);  // neither --mesh nor --product: a usage error
  EXPECT_EQ(Cli("plan --product closure --mesh a.stl").code, 2);  // both
  EXPECT_EQ(Cli("plan --product closure --mu 0").code, 3);
  EXPECT_EQ(Cli("plan --product closure --method random").code, 3);
  EXPECT_EQ(Cli("plan --product closure --nodes vertices --method exhaustive --fingers 5").code, 3);
  EXPECT_EQ(Cli("frobnicate").code, 2);
  const CliRun help = Cli("plan --help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--evaluations"), std::string::npos);
  EXPECT_NE(help.out.find("Exit codes"), std::string::npos);
}

TEST(Cli, NoForceClosureIsAnExplicitResultWithExitCode1) {
  testing::TempDir dir;
  // A 0.2 mm sheet and tiny friction.
  datasets::SaveMesh(dir.File("sheet.stl"), geometry::MakeBox({0.04, 0.04, 0.0002}));
  const CliRun r = Cli("plan --mesh " + dir.File("sheet.stl") + " --mu 0.0001 --spacing 4 --out " +
                       dir.File("g.json"));
  EXPECT_EQ(r.code, 1) << r.out;
  nlohmann::json j;
  std::ifstream(dir.File("g.json")) >> j;
  EXPECT_FALSE(j["force_closure"].get<bool>());
  EXPECT_FALSE(j["reason"].get<std::string>().empty());
  EXPECT_EQ(j["contacts"].size(), 3u);
}

// Force closed but with the centre of mass outside the support polygon: the box's fingertips
// kept within 21 mm of each other and a short search give SSM -7.6 mm (the full search finds a
// positive one). That is no stable grasp: said in the JSON and the summary, and exit 1 (it was
// "force closure yes" and exit 0).
TEST(Cli, AForceClosedGraspWithTheCentreOfMassOutsideItsSupportIsNotStable) {
  testing::TempDir dir;
  const std::string base = "plan --product box --max-span 0.021 --out ";
  const CliRun r = Cli(base + dir.File("g.json") + " --evaluations 3000");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("stable NO"), std::string::npos) << r.out;
  const nlohmann::json j = testing::ReadJson(dir.File("g.json"));
  EXPECT_TRUE(j["force_closure"].get<bool>());
  EXPECT_LE(j["ssm"].get<double>(), 0);
  EXPECT_FALSE(j["stable"].get<bool>());
  EXPECT_EQ(j["reason"].get<std::string>().rfind("no stable grasp", 0), 0u) << j["reason"];
  // The full search: stable, exit 0.
  const CliRun full = Cli(base + dir.File("full.json"));
  EXPECT_EQ(full.code, 0) << full.out;
  const nlohmann::json f = testing::ReadJson(dir.File("full.json"));
  EXPECT_GT(f["ssm"].get<double>(), 0);
  EXPECT_TRUE(f["stable"].get<bool>());
}

// table1 prints the paper's nine rows (three products, 3-5 fingers); the GA never ends below the
// SSM it started from and every row is force-closed. On the closure (a round cap of radius
// r = 15 mm, the centre of mass on its axis) no n-gon of contacts beats the regular one, whose
// margin is r cos(pi / n): the GA reaches it within 2 % and never exceeds it.
TEST(Cli, ExportsProductsAndPrintsTable1) {
  testing::TempDir dir;
  EXPECT_EQ(Cli("product --name irregular-1 --out " + dir.File("p.ply")).code, 0);
  EXPECT_EQ(Cli("plan --mesh " + dir.File("p.ply") + " --quiet").code, 0);
  const auto t = Cli("table1 --seed 1");
  ASSERT_EQ(t.code, 0) << t.out;
  std::istringstream lines(t.out);
  std::string line;
  int rows = 0, closure_rows = 0;
  while (std::getline(lines, line)) {
    std::istringstream in(line);
    std::string product, closure;
    int fingers = 0, nodes = 0;
    double initial = 0, final_ssm = 0, epsilon = 0;
    if (!(in >> product >> fingers >> nodes >> initial >> final_ssm >> epsilon >> closure))
      continue;
    ++rows;
    EXPECT_GE(fingers, 3) << line;
    EXPECT_LE(fingers, 5) << line;
    EXPECT_GE(final_ssm, initial) << line;
    EXPECT_GT(epsilon, 0) << line;
    EXPECT_EQ(closure, "yes") << line;
    if (product == "closure") {
      const double optimum = 15.0 * std::cos(std::numbers::pi / fingers);
      EXPECT_LE(final_ssm, optimum + 0.01) << line;
      EXPECT_GE(final_ssm, 0.98 * optimum) << line;
      ++closure_rows;
    }
  }
  EXPECT_EQ(rows, 9) << t.out;
  EXPECT_EQ(closure_rows, 3) << t.out;
}

}  // namespace
}  // namespace stablegrasp
