// Independent references computed by Debian's python3: run a script, read back the
// whitespace-separated numbers it prints.
#pragma once

#include <string>
#include <vector>

namespace handpose::testing {

// Runs `script` with /usr/bin/python3 -c; a non-zero exit is a test failure (with stderr).
std::vector<double> PythonNumbers(const std::string& script);

}  // namespace handpose::testing
