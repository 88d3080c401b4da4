#include "mskstab/io/output.hpp"

#include <fstream>
#include <limits>
#include <sstream>

#include "helpers.hpp"

namespace mskstab::io {
namespace {

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(Output, CsvNeverWritesNaN) {
  const auto dir = std::filesystem::temp_directory_path() / "mskstab_test_output";
  ensure_directory(dir);
  Csv csv({"t [s]", "x [m]"});
  csv.row({0.0, std::numeric_limits<double>::quiet_NaN()}).row({1.0, 2.5});
  csv.write(dir / "a.csv");
  EXPECT_EQ(read(dir / "a.csv"), "t [s],x [m]\n0,\n1,2.5\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "a.csv.tmp"));
}

TEST(Output, JsonNonFiniteIsNull) {
  EXPECT_TRUE(number(std::numeric_limits<double>::infinity()).is_null());
  EXPECT_TRUE(number(std::nan("")).is_null());
  EXPECT_EQ(number(2.0), nlohmann::json(2.0));
  EXPECT_EQ(matrix(Mat2::Identity()).dump(), "[[1.0,0.0],[0.0,1.0]]");
}

}  // namespace
}  // namespace mskstab::io
