#include "testing/python_numbers.hpp"

#include <sstream>

#include <gtest/gtest.h>

#include "testing/testing.hpp"

namespace handpose::testing {

std::vector<double> PythonNumbers(const std::string& script) {
  const auto r = RunProcess({DebianPython(), "-c", script});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::istringstream in(r.out);
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  return v;
}

}  // namespace handpose::testing
