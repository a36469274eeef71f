#include "options.hpp"

#include <cstdio>

#include "handpose/core/error.hpp"

namespace handpose::crossval {

void AddGraspOptions(CLI::App& app, experiment::GraspOptions* o, bool* no_figures) {
  cli::PathOption(app.add_option("--data", o->data, "handpose.grasp_samples file(s), or folders holding samples.h5 (several: concatenated)")
                      ->required()
                      ->delimiter(',')
                      ->check(cli::ExistingPath()));
  app.add_option("--split", o->split, "object | subject | trial | kfold")->required();
  app.add_option("--k", o->k, "Number of folds for --split kfold")->capture_default_str();
  cli::PathOption(app.add_option("--folds-file", o->folds_file, "Fold plan (handpose.folds JSON) to use instead of making one"));
  app.add_option("--networks", o->networks, "Comma list: hand, gaze, combined, vr-hand, vr-gaze, vr-combined, centroid")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--epochs", o->epochs, "Training epochs (0 = the network config's, 40 in the thesis)")->capture_default_str();
  app.add_option("--sequence-length", o->sequence_length, "LSTM window L (0 = the network config's)")->capture_default_str();
  app.add_option("--frame-stride", o->frame_stride, "Use every K-th video frame of each trial (fps / K; config L scaled by 1/K)")->capture_default_str();
  cli::PathOption(app.add_option("--train-configs", o->train_configs,
                                 "Folder of <network><suffix>.toml training configs (must hold one per network trained)")
                      ->capture_default_str());
  app.add_option("--config-suffix", o->config_suffix, "Suffix of the training config names, e.g. -task");
  app.add_option("--checkpoint", o->checkpoint, "Evaluate the last or best (lowest training loss) checkpoint")->capture_default_str();
  cli::PathOption(app.add_option("--report", o->report, "Output folder (folds.json, run.json, fold folders, tables, figures, report.md)")->required());
  app.add_option("--title", o->title, "Report title");
  app.add_option("--thesis-table", o->thesis_table, "Thesis table to compare with: 6.2, 6.3, 6.4, 6.5, 7.2");
  app.add_option("--min-class-frames", o->min_class_frames, "Drop grasp classes with fewer frames (task experiment: 75)")->capture_default_str();
  app.add_option("--min-class-groups", o->min_class_groups, "Drop grasp classes seen in fewer held-out groups (subjects, objects, trials)")->capture_default_str();
  app.add_option("--cocluster-groups", o->cocluster_groups, "Group the grasps into N groups by co-clustering a first pass's confusion matrix (task experiment: 4)")->capture_default_str();
  app.add_option("--cocluster-network", o->cocluster_network, "Network whose first-pass confusion matrix is co-clustered")->capture_default_str();
  cli::PathOption(app.add_option("--groups", o->groups_file, "Class grouping (handpose.class_grouping JSON) to apply"));
  app.add_option("--steps", o->steps, "Normalised time steps per grasp (Figs. 6.16, 6.17)")->capture_default_str();
  app.add_option("--before-touch-ms", o->before_touch_ms, "Window before the touching point (Fig. 6.18)")->capture_default_str();
  app.add_option("--area-class", o->area_class, "Grasp class of the likelihood area plots (0 = every grasp class)")->capture_default_str();
  app.add_flag("--area-to-touch", o->area_to_touch, "Normalise area plots from grasp begin to the touching point (Fig. 8.3)");
  app.add_flag("--no-figures", *no_figures, "Tables and results.json only (no gnuplot needed)");
  app.add_option("--centroid-window", o->centroid_window, "Window (frames) of the centroid baseline's gaze mean")->capture_default_str();
}

void AddEstimationOptions(CLI::App& app, experiment::EstimationOptions* o) {
  cli::PathOption(app.add_option("--train", o->train, "Training session (handpose.session)")->required()->check(cli::ExistingPath()));
  cli::PathOption(app.add_option("--test", o->test, "Test session (handpose.session)")->check(cli::ExistingPath()));
  app.add_flag("--loto", o->loto, "Leave one trial out within --train instead of --test (one fold per trial)");
  cli::PathOption(app.add_option("--report", o->report, "Output folder")->required());
  cli::PathOption(app.add_option("--hand-model", o->hand_model, "Hand model TOML (FK for the IK baselines)")->capture_default_str());
  app.add_option("--methods", o->methods, "Methods to run")->capture_default_str()->check(
      CLI::IsMember({"linear", "quadratic", "cubic", "nn", "pcb_ik", "ceres_ik"}));
  app.add_option("--pcb-iterations", o->pcb_iterations, "PCB IK iterations")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--timing-repeats", o->timing_repeats, "Timing repeats (median reported)")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--trace-iterations", o->trace_iterations, "Iterations shown in Figure 4.3")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--trace-frames", o->trace_frames, "Frames averaged in Figure 4.3")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--lifted-value", o->lifted_value_in, "Encodings' input value of a lifted finger (in)")->capture_default_str();
  app.add_option("--ridge", o->ridge, "Ridge lambda for the encodings")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--translation-scale", o->translation_scale_per_cm, "Labelling pose space: weight of 1 cm vs 1 rad")->capture_default_str();
  app.add_option("--min-combination-share", o->min_combination_share,
                 "A training finger combination counts as recorded from this share of the training contact frames")
      ->capture_default_str()->check(CLI::Range(0.0, 0.99));
  app.add_option("--nn-method", o->nn_method, "Pose-database search: kdtree | brute_force")->capture_default_str()->check(
      CLI::IsMember({"kdtree", "brute_force"}));
}

void AddFoldOptions(CLI::App& app, std::string* fold, int* jobs) {
  app.add_option("--fold", *fold, "Run only fold K (0-based), or 'env' for $SLURM_ARRAY_TASK_ID / $HANDPOSE_FOLD");
  app.add_option("--jobs", *jobs, "Folds run in parallel as child processes (--threads split between them)")->capture_default_str();
}

void AddSubmitOptions(CLI::App& app, SubmitCli* s) {
  app.add_option("--submit", s->submit, "Submit the folds as a job array and the merge after them instead of running: slurm")
      ->check(CLI::IsMember({"slurm"}));
  app.add_option("--partition", s->slurm.partition, "sbatch --partition (default: the cluster's)");
  app.add_option("--time", s->slurm.time, "sbatch --time per fold task and for the merge, e.g. 04:00:00");
  app.add_option("--cpus-per-task", s->slurm.cpus_per_task, "sbatch --cpus-per-task (the tasks' --threads default)")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  app.add_option("--mem", s->slurm.mem, "sbatch --mem per task, e.g. 8G");
  app.add_option("--account", s->slurm.account, "sbatch --account");
  app.add_option("--sbatch-arg", s->slurm.sbatch_args, "Any other sbatch option, once per option: --sbatch-arg=--qos=normal")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  app.add_flag("--dry-run", s->slurm.dry_run, "With --submit: write DIR/slurm/*.sbatch and print the sbatch commands; submit nothing");
}

void Submit(const SubmitCli& s, const experiment::Plan& plan, cli::RunContext& ctx) {
  const experiment::SlurmSubmission sub = experiment::SubmitPlanToSlurm(plan, s.slurm);
  auto& j = ctx.summary();
  j["submit"] = "slurm";
  j["dry_run"] = s.slurm.dry_run;
  j["num_folds"] = plan.folds.size();
  for (const auto& f : plan.folds) j["fold_names"].push_back(f.name);
  j["folds_job_id"] = sub.folds_job_id;
  j["merge_job_id"] = sub.merge_job_id;
  j["folds_command"] = sub.folds_command;
  j["merge_command"] = sub.merge_command;
  ctx.AddOutput("folds_sbatch", sub.scripts.folds.string());
  ctx.AddOutput("merge_sbatch", sub.scripts.merge.string());
  if (ctx.common().json) return;
  if (s.slurm.dry_run) {
    std::printf("%s", sub.shell_commands.c_str());
    if (!sub.shell_commands.empty() && sub.shell_commands.back() != '\n') std::printf("\n");
  } else {
    std::printf("folds job %s (%zu array tasks), merge job %s (afterok)\n", sub.folds_job_id.c_str(), plan.folds.size(),
                sub.merge_job_id.c_str());
  }
}

}  // namespace handpose::crossval
