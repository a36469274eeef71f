// Reading and writing `handpose.session` files (docs/data-format.md) as TrainingSets.
// Which pose columns are angles comes from dof_units (rad / cm); which angles wrap comes
// from the hand model when one is given (HandModel::wrap_mask), else from the free root
// joint's convention: root_rz (yaw) and root_rx (roll) span a full turn.
#pragma once

#include <filesystem>
#include <string>

#include "handpose/core/provenance.hpp"
#include "handpose/estimation/training_set.hpp"
#include "handpose/io/formats.hpp"

namespace handpose::kinematics {
class HandModel;
}

namespace handpose::estimation {

using io::kSessionFormat;
using io::kSessionFormatVersion;

// Throws IoError / InputError naming the file, the dataset and the frame for every
// violation of the format's invariants (shapes, units, NaN, contact consistency, time
// order). With `model`, its DOF names must equal the session's.
TrainingSet ReadSession(const std::filesystem::path& path, const kinematics::HandModel* model = nullptr);

// Writes a session (tests, simulators). `provenance` may be default-constructed.
void WriteSession(const std::filesystem::path& path, const TrainingSet& set, const Provenance& provenance);

}  // namespace handpose::estimation
