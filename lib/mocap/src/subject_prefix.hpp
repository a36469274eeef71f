// Vicon writes marker labels as "Subject:Marker" in C3D and in Nexus CSV alike; both readers
// take the subject from that prefix and strip it from the labels.
#pragma once

#include <string>
#include <vector>

namespace handpose::io::detail {

// The prefix "Name:" shared by every label that has a colon, or "" when labels carry none
// or several different prefixes.
std::string CommonSubjectPrefix(const std::vector<std::string>& labels);

}  // namespace handpose::io::detail
