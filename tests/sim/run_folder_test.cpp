// Run folders: the manifest, the commit protocol (stale own files deleted,
// foreign files kept, dead temporaries swept, a failed commit leaves no
// manifest and no temporaries) and verify_run_folder on tampered folders.
#include "fleetpick/sim/run_folder.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "fleetpick/core/sha256.h"

namespace fleetpick::sim {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class RunFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("fleetpick-run-folder-") + info->name() + "-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string run_dir() const { return (dir_ / "run").string(); }
  fs::path file(const std::string& name) const { return dir_ / "run" / name; }
  void put(const std::string& name, const std::string& content) const {
    fs::create_directories(dir_ / "run");
    std::ofstream(file(name), std::ios::binary) << content;
  }
  std::string slurp(const std::string& name) const {
    std::ifstream in(file(name), std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_ / "run"))
      names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }
  fs::path dir_;
  const RunIdentity id_{"simulate", std::string(64, 'a'), {{"replication", 0}}};
};

TEST_F(RunFolder, ManifestListsEveryFileWithSizeAndHash) {
  const std::vector<RunFile> files = {{"summary.json", "{}\n"}, {"visits.csv", "robot\n0\n"}};
  ASSERT_TRUE(write_run_folder(run_dir(), id_, files).ok());
  EXPECT_EQ(entries(), (std::vector<std::string>{"manifest.json", "summary.json", "visits.csv"}));
  const auto m = nlohmann::json::parse(slurp("manifest.json"));
  EXPECT_EQ(m["schema"], "fleetpick.manifest/1");
  EXPECT_EQ(m["command"], "simulate");
  EXPECT_EQ(m["scenario_sha256"], std::string(64, 'a'));
  EXPECT_EQ(m["run_id"], run_id(id_));
  ASSERT_EQ(m["files"].size(), 2u);
  EXPECT_EQ(m["files"][1]["name"], "visits.csv");
  EXPECT_EQ(m["files"][1]["size"], 8);
  EXPECT_EQ(m["files"][1]["sha256"], sha256_hex("robot\n0\n"));
  EXPECT_EQ(slurp("visits.csv"), "robot\n0\n");
  auto verified = verify_run_folder(run_dir());
  ASSERT_TRUE(verified.ok()) << verified.error().message;
  EXPECT_EQ(verified->files, 2u);
  EXPECT_EQ(verified->run_id, run_id(id_));
}

TEST_F(RunFolder, RunIdDependsOnTheRunNotTheClock) {
  RunIdentity other = id_;
  EXPECT_EQ(run_id(id_), run_id(other));
  EXPECT_EQ(run_id(id_).size(), 16u);
  other.parameters["replication"] = 1;
  EXPECT_NE(run_id(id_), run_id(other));
  other = id_;
  other.scenario_sha256 = std::string(64, 'b');
  EXPECT_NE(run_id(id_), run_id(other));
}

TEST_F(RunFolder, StaleOwnFilesGoForeignFilesStay) {
  put("notes.txt", "mine\n");
  put("events.csv.bak", "also mine\n");
  fs::create_directories(file("compare.json"));  // a folder is never ours to delete
  ASSERT_TRUE(write_run_folder(run_dir(), id_, {{"summary.json", "1"}, {"events.csv", "e"}}).ok());
  ASSERT_TRUE(write_run_folder(run_dir(), id_, {{"summary.json", "2"}}).ok());
  EXPECT_EQ(entries(), (std::vector<std::string>{"compare.json", "events.csv.bak", "manifest.json",
                                                 "notes.txt", "summary.json"}));
  EXPECT_EQ(slurp("notes.txt"), "mine\n");
  EXPECT_EQ(slurp("summary.json"), "2");
  // A compare.json folder is not a file of ours, so verify passes over it.
  EXPECT_TRUE(verify_run_folder(run_dir()).ok());
}

TEST_F(RunFolder, TemporariesOfDeadWritersAreSwept) {
  const pid_t child = fork();
  if (child == 0) _exit(0);
  ASSERT_GT(child, 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);  // now a pid nobody runs
  const std::string dead = std::to_string(child);
  put(".visits.csv.fleetpick-tmp." + dead + ".3", "half a fi");
  put(".notes.txt.fleetpick-tmp." + dead + ".3", "not a name of ours");
  put(".summary.json.fleetpick-tmp.1.0", "pid 1 runs: a live writer's");
  ASSERT_TRUE(write_run_folder(run_dir(), id_, {{"visits.csv", "v"}}).ok());
  EXPECT_FALSE(fs::exists(file(".visits.csv.fleetpick-tmp." + dead + ".3")));
  EXPECT_TRUE(fs::exists(file(".notes.txt.fleetpick-tmp." + dead + ".3")));
  EXPECT_TRUE(fs::exists(file(".summary.json.fleetpick-tmp.1.0")));
}

TEST_F(RunFolder, FailedCommitLeavesNoManifestAndNoTemporaries) {
  ASSERT_TRUE(write_run_folder(run_dir(), id_, {{"summary.json", "old"}}).ok());
  fs::create_directories(file("visits.csv") / "blocker");  // the rename onto it fails
  const Status st =
      write_run_folder(run_dir(), id_, {{"summary.json", "new"}, {"visits.csv", "v"}});
  ASSERT_FALSE(st.ok());
  EXPECT_THAT(st.error().message, HasSubstr("visits.csv: cannot replace file"));
  EXPECT_THAT(st.error().message, HasSubstr("without manifest.json (incomplete)"));
  EXPECT_EQ(entries(), (std::vector<std::string>{"summary.json", "visits.csv"}));
  const auto verified = verify_run_folder(run_dir());
  ASSERT_FALSE(verified.ok());
  EXPECT_THAT(verified.error().message, HasSubstr("manifest.json: missing"));
}

TEST_F(RunFolder, VerifyNamesTheFileThatDiffers) {
  ASSERT_TRUE(write_run_folder(
                  run_dir(), id_,
                  {{"summary.json", "{\"a\": 1}\n"}, {"visits.csv", "x\n"}, {"orders.csv", "o\n"}})
                  .ok());
  put("summary.json", "{\"a\": 2}\n");  // same size, other bytes
  put("visits.csv", "xy\n");
  fs::remove(file("orders.csv"));
  put("events.csv", "from an earlier run\n");
  const auto verified = verify_run_folder(run_dir());
  ASSERT_FALSE(verified.ok());
  const std::string& m = verified.error().message;
  EXPECT_THAT(m, HasSubstr(file("summary.json").string() + ": SHA-256 differs from manifest.json"));
  EXPECT_THAT(m, HasSubstr(file("visits.csv").string() + ": 3 bytes, manifest.json says 2"));
  EXPECT_THAT(m, HasSubstr(file("orders.csv").string() + ": missing (listed in manifest.json)"));
  EXPECT_THAT(m, HasSubstr(file("events.csv").string() + ": not listed in manifest.json"));
}

TEST_F(RunFolder, VerifyRefusesBrokenManifests) {
  put("manifest.json",
      "{\"schema\": \"fleetpick.manifest/1\", \"files\": [{\"name\": \"../x\", \"size\": 1, "
      "\"sha256\": \"" +
          std::string(64, '0') + "\"}]}");
  auto v = verify_run_folder(run_dir());
  ASSERT_FALSE(v.ok());
  EXPECT_THAT(v.error().message, HasSubstr("key 'files[0]'"));
  put("manifest.json", "{\"schema\": 3}");
  v = verify_run_folder(run_dir());
  ASSERT_FALSE(v.ok());
  EXPECT_THAT(v.error().message, HasSubstr("key 'schema'"));
  put("manifest.json", "{");
  v = verify_run_folder(run_dir());
  ASSERT_FALSE(v.ok());
  EXPECT_THAT(v.error().message, HasSubstr("manifest.json: not a JSON object"));
}

}  // namespace
}  // namespace fleetpick::sim
