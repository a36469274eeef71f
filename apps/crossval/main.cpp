// handpose-crossval: evaluation experiments, one subcommand each; the experiments themselves
// live in lib/experiment.
#include "estimation_command.hpp"
#include "grasp_command.hpp"
#include "merge_command.hpp"
#include "plan_command.hpp"

int main(int argc, char** argv) {
  return handpose::cli::AppMain(argc, argv, "handpose-crossval",
                                "Cross-validated evaluation of the handpose methods; one subcommand per experiment.",
                                {handpose::crossval::EstimationCommand(), handpose::crossval::GraspCommand(),
                                 handpose::crossval::PlanCommand(), handpose::crossval::MergeCommand()});
}
