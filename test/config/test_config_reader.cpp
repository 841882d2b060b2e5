// ConfigReader: types, ranges, nested keys, matrices, paths and the wording of its errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "vins/common/config_reader.h"
#include "vins/common/param_checks.h"

namespace {

namespace fs = std::filesystem;

class ConfigReaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("vins_config_reader_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& text, const std::string& name = "c.yaml") {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }

  /// The message of the ConfigError that @p f throws ("" if it throws none).
  template <typename F>
  static std::string errorOf(F&& f) {
    try {
      f();
    } catch (const vins::ConfigError& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
};

const char* kSample = R"(%YAML:1.0
an_int: 150
a_real: 0.04
int_as_real: 0
a_string: "/cam0/image_raw"
a_flag: 1
bad_flag: 2
nan_value: .nan
quoted_number: "0.08"
relative: "masks/m.png"
absolute: "/tmp/abs/"
homed: "~/out/"
block:
   fx: 458.654
   nested:
      deep: 3
m33: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
seq3: [1.5, 2.5, 3.5]
)";

TEST_F(ConfigReaderTest, ReadsTypedValues) {
  const vins::ConfigReader r(write(kSample));
  EXPECT_EQ(r.getInt("an_int"), 150);
  EXPECT_DOUBLE_EQ(r.getDouble("a_real"), 0.04);
  EXPECT_DOUBLE_EQ(r.getDouble("int_as_real"), 0.0);
  EXPECT_DOUBLE_EQ(r.getDouble("an_int"), 150.0);
  EXPECT_EQ(r.getString("a_string"), "/cam0/image_raw");
  EXPECT_TRUE(r.getFlag("a_flag"));
  EXPECT_DOUBLE_EQ(r.getDouble("block.fx"), 458.654);
  EXPECT_EQ(r.getInt("block.nested.deep"), 3);
  EXPECT_TRUE(r.getMatrix("m33", 3, 3).isIdentity());
  EXPECT_DOUBLE_EQ(r.getMatrix("seq3", 3, 1)(2, 0), 3.5);
  EXPECT_TRUE(r.has("block.fx"));
  EXPECT_FALSE(r.has("block.fy"));
  EXPECT_FALSE(r.has("nothing.at.all"));
}

TEST_F(ConfigReaderTest, ResolvesPathsAgainstTheConfigFolder) {
  const vins::ConfigReader r(write(kSample));
  EXPECT_EQ(r.directory(), fs::absolute(dir_).lexically_normal().string());
  EXPECT_EQ(r.getPath("relative"), (fs::absolute(dir_) / "masks/m.png").lexically_normal().string());
  EXPECT_EQ(r.getPath("absolute"), "/tmp/abs/");
  const char* home = std::getenv("HOME");
  ASSERT_NE(home, nullptr);
  EXPECT_EQ(r.getPath("homed"), (fs::path(home) / "out/").lexically_normal().string());
}

TEST_F(ConfigReaderTest, ErrorsNameFileKeyAndExpectation) {
  const std::string path = write(kSample);
  const vins::ConfigReader r(path);
  const std::string missing = errorOf([&] { r.getInt("max_cnt"); });
  EXPECT_NE(missing.find(path), std::string::npos) << missing;
  EXPECT_NE(missing.find("key 'max_cnt'"), std::string::npos) << missing;
  EXPECT_NE(missing.find("missing"), std::string::npos) << missing;

  const std::string typo = errorOf([&] { r.getInt("an_itn"); });
  EXPECT_NE(typo.find("'an_int': misspelled?"), std::string::npos) << typo;

  const std::string real_for_int = errorOf([&] { r.getInt("a_real"); });
  EXPECT_NE(real_for_int.find("expected an integer, got the number 0.04"), std::string::npos)
      << real_for_int;

  const std::string quoted = errorOf([&] { r.getDouble("quoted_number"); });
  EXPECT_NE(quoted.find("expected a number, got the string '0.08'"), std::string::npos) << quoted;

  const std::string nan = errorOf([&] { r.getDouble("nan_value"); });
  EXPECT_NE(nan.find("finite"), std::string::npos) << nan;

  const std::string flag = errorOf([&] { r.getFlag("bad_flag"); });
  EXPECT_NE(flag.find("expected 0 or 1, got 2"), std::string::npos) << flag;

  const std::string range = errorOf([&] { r.getInt("an_int", 0, 100); });
  EXPECT_NE(range.find("in [0, 100], got 150"), std::string::npos) << range;
  const std::string lower = errorOf([&] { r.getDouble("a_real", 1.0); });
  EXPECT_NE(lower.find("expected a number >= 1, got 0.04"), std::string::npos) << lower;
  const std::string upper = errorOf([&] { r.getInt("an_int", std::numeric_limits<int>::min(), 99); });
  EXPECT_NE(upper.find("expected an integer <= 99, got 150"), std::string::npos) << upper;

  const std::string shape = errorOf([&] { r.getMatrix("m33", 3, 1); });
  EXPECT_NE(shape.find("expected a 3x1 matrix, got 3x3"), std::string::npos) << shape;

  const std::string seq = errorOf([&] { r.getMatrix("seq3", 2, 2); });
  EXPECT_NE(seq.find("expected 4 numbers"), std::string::npos) << seq;

  const std::string nested = errorOf([&] { r.getDouble("block.fy"); });
  EXPECT_NE(nested.find("key 'block.fy'"), std::string::npos) << nested;
  EXPECT_NE(nested.find("'fx': misspelled?"), std::string::npos) << nested;

  const std::string string_for_number = errorOf([&] { r.getString("an_int"); });
  EXPECT_NE(string_for_number.find("expected a string, got the integer 150"), std::string::npos)
      << string_for_number;
}

// The shape of an !!opencv-matrix is checked before OpenCV allocates it (fuzz_config made it
// allocate 48 GB for a `rows` of ".").
TEST_F(ConfigReaderTest, ChecksTheMatrixShapeBeforeReadingIt) {
  const vins::ConfigReader r(write(R"(%YAML:1.0
dot_rows: !!opencv-matrix
   rows: .
   cols: 3
   dt: d
   data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
huge_rows: !!opencv-matrix
   rows: 2000000000
   cols: 3
   dt: d
   data: [1, 0, 0]
)"));
  const std::string dot = errorOf([&] { r.getMatrix("dot_rows", 3, 3); });
  EXPECT_NE(dot.find("integer rows and cols"), std::string::npos) << dot;
  const std::string huge = errorOf([&] { r.getMatrix("huge_rows", 3, 3); });
  EXPECT_NE(huge.find("expected a 3x3 matrix, got 2000000000x3"), std::string::npos) << huge;
}

TEST_F(ConfigReaderTest, RejectsUnreadableFiles) {
  const std::string none = errorOf([&] { vins::ConfigReader r((dir_ / "absent.yaml").string()); });
  EXPECT_NE(none.find("does not exist"), std::string::npos) << none;

  const std::string folder = errorOf([&] { vins::ConfigReader r(dir_.string()); });
  EXPECT_NE(folder.find("is a folder"), std::string::npos) << folder;

  const std::string bad = write("%YAML:1.0\nkey: [1, 2\nother: {\n", "bad.yaml");
  const std::string malformed = errorOf([&] { vins::ConfigReader r(bad); });
  EXPECT_NE(malformed.find("malformed YAML"), std::string::npos) << malformed;

  const std::string empty = write("%YAML:1.0\n", "empty.yaml");
  const std::string empty_msg = errorOf([&] { vins::ConfigReader r(empty); });
  EXPECT_NE(empty_msg.find(empty), std::string::npos) << empty_msg;
  EXPECT_FALSE(empty_msg.empty());
}

TEST(ParamChecks, MessagesCarryKeyAndValue) {
  try {
    vins::requirePositive("acc_n", -0.08);
    FAIL() << "no error";
  } catch (const vins::ConfigError& e) {
    EXPECT_STREQ(e.what(), "key 'acc_n': expected a finite number > 0, got -0.08");
  }
  EXPECT_THROW(vins::requireInRange("td", std::nan(""), -1.0, 1.0), vins::ConfigError);
  EXPECT_NO_THROW(vins::requireInRange("td", 0.5, -1.0, 1.0));
  EXPECT_NO_THROW(vins::requireNonNegative("skip_dis", 0.0));
}

}  // namespace
