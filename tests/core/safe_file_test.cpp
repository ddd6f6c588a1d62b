// Atomic replacement of files, cleanup of temporaries on every failure path,
// the temporary-name format, interrupt deferral, and SHA-256 against the
// FIPS 180-2 test vectors.
#include "fleetpick/core/safe_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "fleetpick/core/csv.h"
#include "fleetpick/core/sha256.h"

namespace fleetpick {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class SafeFile : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("fleetpick-safe-file-") + info->name() + "-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_))
      names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }
  static std::string slurp(const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  fs::path dir_;
};

TEST_F(SafeFile, WritesAndReplacesWithoutLeavingTemporaries) {
  ASSERT_TRUE(write_text_file(path("a.txt"), "first\n").ok());
  EXPECT_EQ(slurp(path("a.txt")), "first\n");
  ASSERT_TRUE(write_text_file(path("a.txt"), "second, longer\n").ok());
  EXPECT_EQ(slurp(path("a.txt")), "second, longer\n");
  ASSERT_TRUE(write_text_file(path("a.txt"), "").ok());
  EXPECT_EQ(slurp(path("a.txt")), "");
  EXPECT_EQ(entries(), std::vector<std::string>{"a.txt"});
}

TEST_F(SafeFile, FailedReplaceLeavesNoTemporaryAndNamesThePath) {
  // The target is a folder: the temporary is written, the rename fails.
  fs::create_directories(dir_ / "target");
  fs::create_directories(dir_ / "target" / "inside");
  const Status st = write_text_file(path("target"), "data");
  ASSERT_FALSE(st.ok());
  EXPECT_THAT(st.error().message, HasSubstr(path("target") + ": cannot replace file"));
  EXPECT_EQ(entries(), std::vector<std::string>{"target"});
}

TEST_F(SafeFile, MissingFolderFailsAndCreatesNothing) {
  const Status st = write_text_file(path("no/such/folder/x.txt"), "data");
  ASSERT_FALSE(st.ok());
  EXPECT_THAT(st.error().message, HasSubstr("x.txt: cannot write file"));
  EXPECT_TRUE(entries().empty());
}

TEST_F(SafeFile, UncommittedPendingFileIsDeletedAndTargetKept) {
  ASSERT_TRUE(write_text_file(path("keep.csv"), "old\n").ok());
  std::string temp;
  {
    auto pending = PendingFile::write(path("keep.csv"), "new\n");
    ASSERT_TRUE(pending.ok()) << pending.error().message;
    temp = pending->temp_path();
    EXPECT_TRUE(fs::exists(temp));
    EXPECT_EQ(slurp(temp), "new\n");
    EXPECT_EQ(slurp(path("keep.csv")), "old\n");
  }
  EXPECT_FALSE(fs::exists(temp));
  EXPECT_EQ(slurp(path("keep.csv")), "old\n");
  EXPECT_EQ(entries(), std::vector<std::string>{"keep.csv"});
}

TEST_F(SafeFile, CommitReplacesTarget) {
  ASSERT_TRUE(write_text_file(path("x.json"), "{}\n").ok());
  auto pending = PendingFile::write(path("x.json"), "[1]\n");
  ASSERT_TRUE(pending.ok());
  ASSERT_TRUE(pending->commit().ok());
  EXPECT_EQ(slurp(path("x.json")), "[1]\n");
  EXPECT_FALSE(pending->commit().ok());  // nothing left to commit
  EXPECT_EQ(entries(), std::vector<std::string>{"x.json"});
}

TEST_F(SafeFile, RemovePendingTempFilesDeletesEveryRegisteredTemporary) {
  auto a = PendingFile::write(path("a.csv"), "a");
  auto b = PendingFile::write(path("b.csv"), "b");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(entries().size(), 2u);
  remove_pending_temp_files();  // what the SIGINT handler does
  EXPECT_TRUE(entries().empty());
}

TEST_F(SafeFile, TemporaryNamesParseBackToTargetAndPid) {
  auto pending = PendingFile::write(path("visits.csv"), "v");
  ASSERT_TRUE(pending.ok());
  const std::string name = fs::path(pending->temp_path()).filename().string();
  EXPECT_EQ(fs::path(pending->temp_path()).parent_path(), dir_);
  std::string target;
  long pid = 0;
  ASSERT_TRUE(parse_temp_name(name, &target, &pid)) << name;
  EXPECT_EQ(target, "visits.csv");
  EXPECT_EQ(pid, static_cast<long>(::getpid()));
  for (const char* other :
       {"visits.csv", ".visits.csv", ".visits.csv.fleetpick-tmp.", ".visits.csv.fleetpick-tmp.12",
        ".visits.csv.fleetpick-tmp.x.1", ".visits.csv.fleetpick-tmp.12.", ".fleetpick-tmp.1.2"})
    EXPECT_FALSE(parse_temp_name(other, nullptr, nullptr)) << other;
}

int g_delivered = 0;
extern "C" void count_signal(int) { ++g_delivered; }

TEST(CommitSection, HoldsSigintUntilItEnds) {
  struct sigaction action {
  }, old{};
  action.sa_handler = count_signal;
  sigemptyset(&action.sa_mask);
  ASSERT_EQ(sigaction(SIGINT, &action, &old), 0);
  g_delivered = 0;
  {
    CommitSection section;
    ::raise(SIGINT);
    EXPECT_EQ(g_delivered, 0);  // held back
  }
  EXPECT_EQ(g_delivered, 1);  // delivered once the section is over
  sigaction(SIGINT, &old, nullptr);
}

TEST(Sha256, MatchesStandardTestVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

}  // namespace
}  // namespace fleetpick
