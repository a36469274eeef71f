#include "handpose/estimation/evaluation.hpp"

#include <algorithm>
#include <chrono>
#include <memory>
#include <set>

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/progress.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/core/units.hpp"
#include "handpose/estimation/model_file.hpp"
#include "handpose/estimation/nn_estimator.hpp"

namespace handpose::estimation {

std::string EvaluationOptions::Validate() const {
  static const std::set<std::string> known = {"linear", "quadratic", "cubic", "nn", "pcb_ik", "ceres_ik"};
  if (methods.empty()) return "methods: expected at least one method";
  for (const auto& m : methods)
    if (!known.contains(m)) return "methods: unknown method '" + m + "' (expected linear, quadratic, cubic, nn, pcb_ik, ceres_ik)";
  if (timing_repeats < 0 || timing_frames < 1) return "timing: repeats must be >= 0 and frames >= 1";
  if (pcb.iterations < 0 || trace_iterations < 0 || trace_frames < 0) return "iterations must be >= 0";
  if (!(holdout_fraction >= 0 && holdout_fraction < 1)) return "holdout_fraction: expected a fraction in [0, 1)";
  if (!(min_combination_share >= 0 && min_combination_share < 1))
    return "min_combination_share: expected a fraction in [0, 1)";
  return "";
}

const MethodResult* EvaluationResult::Find(const std::string& name) const {
  for (const auto& m : methods)
    if (m.name == name) return &m;
  return nullptr;
}

namespace {

struct TrueContact {
  Contact contact;
  int finger;
};

// Contacts sorted by position, as a device reports them: the order carries no label.
std::vector<TrueContact> UnlabelledContacts(const LabelledTouch& touch, const std::array<std::int64_t, kFingers>& ids) {
  std::vector<TrueContact> out;
  for (int f = 0; f < kFingers; ++f)
    if (touch.down(f)) out.push_back({{touch.position_in(f, 0), touch.position_in(f, 1), ids[f]}, f});
  std::sort(out.begin(), out.end(), [](const TrueContact& a, const TrueContact& b) {
    return a.contact.x_in != b.contact.x_in ? a.contact.x_in < b.contact.x_in : a.contact.y_in < b.contact.y_in;
  });
  return out;
}

double MedianOf(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

template <typename F>
double MedianMsPerCall(int repeats, int calls, F&& f) {
  std::vector<double> per_call;
  for (int r = 0; r < repeats; ++r) {
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < calls; ++i) f(i);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    per_call.push_back(1e3 * s / calls);
  }
  return MedianOf(per_call);
}

HoldoutResult RandomHoldout(const TrainingSet& train, const EncoderFitOptions& fit, const EvaluationOptions& options) {
  std::vector<int> fit_rows, held_rows;
  Rng rng = Rng::Derive(options.seed, 0x401d);
  for (int i = 0; i < train.size(); ++i) {
    if (train.touches[i].num_down() == 0) continue;
    (rng.Bernoulli(options.holdout_fraction) ? held_rows : fit_rows).push_back(i);
  }
  HoldoutResult out;
  out.train_frames = static_cast<int>(fit_rows.size());
  if (fit_rows.empty()) return out;
  EncodingEstimator est = TrainEncodingModel(train.Subset(fit_rows), fit, options.lifted_value_in, options.pose_space).MakeEstimator();
  Eigen::VectorXd pose(train.layout.num_dofs());
  for (int row : held_rows) {
    if (train.touches[row].num_down() < 2) continue;
    est.EstimateLabelled(train.touches[row], pose);
    const Eigen::VectorXd truth = train.poses.row(row).transpose();
    out.wrist_cm += WristDistanceCm(train.layout, pose, truth);
    out.joint_angle_deg += kDegPerRad * MeanJointAngleErrorRad(train.layout, pose, truth);
    ++out.holdout_frames;
  }
  if (out.holdout_frames > 0) {
    out.wrist_cm /= out.holdout_frames;
    out.joint_angle_deg /= out.holdout_frames;
  }
  return out;
}

}  // namespace

Smoothness MeasureSmoothness(const PoseLayout& layout, const Eigen::MatrixXd& poses, const std::vector<int>& frames,
                             const std::vector<int>& trial) {
  Smoothness s;
  int pairs = 0;
  for (std::size_t i = 1; i < frames.size(); ++i) {
    if (trial[i] != trial[i - 1] || frames[i] != frames[i - 1] + 1) continue;
    const auto a = static_cast<Eigen::Index>(i - 1), b = static_cast<Eigen::Index>(i);
    s.joint_angle_deg += kDegPerRad * MeanJointAngleErrorRad(layout, poses.row(b).transpose(), poses.row(a).transpose());
    s.wrist_cm += WristDistanceCm(layout, poses.row(b).transpose(), poses.row(a).transpose());
    ++pairs;
  }
  if (pairs > 0) {
    s.joint_angle_deg /= pairs;
    s.wrist_cm /= pairs;
  }
  return s;
}

EvaluationResult EvaluateMethods(const kinematics::HandModel& model, const TrainingSet& train, const TrainingSet& test,
                                 const EvaluationOptions& options) {
  if (const std::string why = options.Validate(); !why.empty()) throw ConfigError("evaluation: " + why);
  const PoseLayout& layout = train.layout;
  if (test.layout.dof_names != layout.dof_names)
    throw InputError("evaluation: the training and test sessions have different DOF names");
  if (model.dof_names() != layout.dof_names)
    throw InputError("evaluation: the hand model's DOFs differ from the sessions' DOFs");
  EvaluationResult result;
  int train_contact_frames = 0;
  for (const auto& t : train.touches)
    if (t.num_down() > 0) {
      ++result.train_combination_frames[t.down_mask];
      ++train_contact_frames;
    }
  if (train_contact_frames == 0) throw InputError("evaluation: the training session has no frame with a contact");
  std::set<std::uint8_t> train_masks;
  for (const auto& [mask, count] : result.train_combination_frames)
    if (count >= options.min_combination_share * train_contact_frames) train_masks.insert(static_cast<std::uint8_t>(mask));

  result.num_train_frames = train.size();
  for (int i = 0; i < test.size(); ++i) {
    const LabelledTouch& t = test.touches[i];
    if (t.num_down() < 2) {
      ++result.skipped_too_few_contacts;
      continue;
    }
    if (!train_masks.contains(t.down_mask)) {
      ++result.skipped_unseen_combination;
      ++result.skipped_combination_frames[t.down_mask];
      continue;
    }
    result.frames.push_back(i);
    result.num_contacts.push_back(t.num_down());
    result.down_mask.push_back(t.down_mask);
    result.trial.push_back(test.trial[i]);
    result.time_s.push_back(test.time_s[i]);
  }
  const auto n = static_cast<Eigen::Index>(result.frames.size());
  result.truth.resize(n, layout.num_dofs());
  for (Eigen::Index k = 0; k < n; ++k) result.truth.row(k) = test.poses.row(result.frames[k]);
  if (n == 0) LogWarn("evaluation: no test frame has >= 2 contacts in a finger combination seen in training");

  // Build every method.
  std::vector<std::unique_ptr<Estimator>> estimators;
  std::unique_ptr<Synergies> synergies;
  PcbIkEstimator* pcb = nullptr;
  for (const std::string& name : options.methods) {
    if (name == "linear" || name == "quadratic" || name == "cubic") {
      EncoderFitOptions fit;
      fit.encoding = ParseEncoding(name);
      fit.ridge_lambda = options.ridge_lambda;
      EstimationModel m = TrainEncodingModel(train, fit, options.lifted_value_in, options.pose_space);
      LogInfo("{}: {}", name, m.fit_summary.BriefReport());
      result.fit_summaries[name] = m.fit_summary;
      if (options.holdout_fraction > 0) result.holdout[name] = RandomHoldout(train, fit, options);
      estimators.push_back(std::make_unique<EncodingEstimator>(m.MakeEstimator()));
    } else if (name == "nn") {
      estimators.push_back(std::make_unique<NearestNeighbourEstimator>(train));
    } else {
      if (!synergies) {
        synergies = std::make_unique<Synergies>(Synergies::Fit(train, model));
        for (int k = 2; k <= 5; ++k) result.explained_variance[k] = synergies->ExplainedVarianceRatio(3 * k - 3);
      }
      if (name == "pcb_ik") {
        auto p = std::make_unique<PcbIkEstimator>(model, *synergies, train, options.pcb);
        pcb = p.get();
        estimators.push_back(std::move(p));
      } else {
        estimators.push_back(std::make_unique<CeresIkEstimator>(model, *synergies, train, options.ceres));
      }
    }
  }

  Progress progress("estimation methods", static_cast<std::int64_t>(estimators.size()), "methods");
  Eigen::VectorXd pose(layout.num_dofs());
  for (auto& est : estimators) {
    MethodResult mr;
    mr.name = est->name();
    StreamingLabeller streaming;
    int streaming_trial = -1;
    for (const char* mode : {kLabelsGiven, kLabelsEstimated, kLabelsStreaming}) {
      ModeResult& r = mr.modes[mode];
      r.poses.resize(n, layout.num_dofs());
      for (Eigen::Index k = 0; k < n; ++k) {
        ThrowIfInterrupted();
        const int row = result.frames[static_cast<std::size_t>(k)];
        const LabelledTouch& touch = test.touches[row];
        if (std::string(mode) == kLabelsGiven) {
          est->EstimateLabelled(touch, pose);
        } else {
          const auto truth = UnlabelledContacts(touch, test.contact_ids[row]);
          std::vector<Contact> contacts;
          for (const auto& c : truth) contacts.push_back(c.contact);
          LabelResult label;
          if (std::string(mode) == kLabelsEstimated) {
            label = est->EstimateUnlabelled(contacts, pose);
          } else {
            if (test.trial[row] != streaming_trial) {
              streaming.Reset();
              streaming_trial = test.trial[row];
            }
            bool relabelled = false;
            label = streaming.Update(*est, contacts, pose, &relabelled);
            mr.relabels_streaming += relabelled ? 1 : 0;
          }
          bool correct = true;
          for (std::size_t c = 0; c < truth.size(); ++c) correct = correct && label.assignment[c] == truth[c].finger;
          r.label_correct.push_back(correct ? 1 : 0);
        }
        const Eigen::VectorXd true_pose = test.poses.row(row).transpose();
        r.wrist_cm.push_back(WristDistanceCm(layout, pose, true_pose));
        r.joint_angle_deg.push_back(kDegPerRad * MeanJointAngleErrorRad(layout, pose, true_pose));
        r.poses.row(k) = pose.transpose();
      }
    }
    if (options.timing_repeats > 0 && n > 0) {
      const bool slow = mr.name == "pcb_ik" || mr.name == "ceres_ik";
      const int calls = static_cast<int>(std::min<Eigen::Index>(n, slow ? 20 : options.timing_frames));
      const int repeats = slow ? std::max(3, options.timing_repeats / 3) : options.timing_repeats;
      std::vector<std::vector<Contact>> contacts(static_cast<std::size_t>(calls));
      for (int i = 0; i < calls; ++i) {
        const int row = result.frames[static_cast<std::size_t>(i)];
        for (const auto& c : UnlabelledContacts(test.touches[row], test.contact_ids[row])) contacts[i].push_back(c.contact);
      }
      mr.time_per_pose_ms = MedianMsPerCall(repeats, calls, [&](int i) {
        est->EstimateLabelled(test.touches[result.frames[static_cast<std::size_t>(i)]], pose);
      });
      mr.time_per_frame_labelling_ms =
          MedianMsPerCall(repeats, calls, [&](int i) { est->EstimateUnlabelled(contacts[i], pose); });
    }
    result.methods.push_back(std::move(mr));
    progress.Advance();
  }
  progress.Finish();

  if (pcb != nullptr && options.trace_iterations > 0) {
    const int frames = static_cast<int>(std::min<Eigen::Index>(n, options.trace_frames));
    result.trace_iterations.resize(static_cast<std::size_t>(options.trace_iterations) + 1);
    result.trace_wrist_cm.assign(result.trace_iterations.size(), 0.0);
    result.trace_joint_angle_deg.assign(result.trace_iterations.size(), 0.0);
    for (int i = 0; i <= options.trace_iterations; ++i) result.trace_iterations[static_cast<std::size_t>(i)] = i;
    for (int k = 0; k < frames; ++k) {
      const int row = result.frames[static_cast<std::size_t>(k)];
      const Eigen::VectorXd true_pose = test.poses.row(row).transpose();
      pcb->Solve(test.touches[row], options.trace_iterations, pose, [&](int it, const Eigen::VectorXd& q) {
        result.trace_wrist_cm[static_cast<std::size_t>(it)] += WristDistanceCm(layout, q, true_pose) / frames;
        result.trace_joint_angle_deg[static_cast<std::size_t>(it)] +=
            kDegPerRad * MeanJointAngleErrorRad(layout, q, true_pose) / frames;
      });
    }
  }
  return result;
}

EvaluationResult EvaluateLeaveOneTrialOut(const kinematics::HandModel& model, const TrainingSet& session,
                                          const EvaluationOptions& options) {
  std::vector<int> trials = session.trial;
  std::sort(trials.begin(), trials.end());
  trials.erase(std::unique(trials.begin(), trials.end()), trials.end());
  if (trials.size() < 2)
    throw InputError(fmt::format("leave-one-trial-out: expected at least 2 trials in the session, got {}", trials.size()));
  EvaluationResult all;
  all.num_folds = static_cast<int>(trials.size());
  all.truth.resize(0, session.layout.num_dofs());
  std::vector<double> trace_weight;
  for (std::size_t fold = 0; fold < trials.size(); ++fold) {
    std::vector<int> train_rows, test_rows;
    for (int i = 0; i < session.size(); ++i) (session.trial[i] == trials[fold] ? test_rows : train_rows).push_back(i);
    LogInfo("leave-one-trial-out: fold {}/{} (trial {}, {} test frames)", fold + 1, trials.size(), trials[fold],
            test_rows.size());
    EvaluationOptions o = options;
    if (fold > 0) {
      o.timing_repeats = 0;  // timings and the hold-out check come from the first fold
      o.holdout_fraction = 0;
    }
    const EvaluationResult r = EvaluateMethods(model, session.Subset(train_rows), session.Subset(test_rows), o);
    if (fold == 0) {
      all.fit_summaries = r.fit_summaries;
      all.holdout = r.holdout;
      all.explained_variance = r.explained_variance;
      all.trace_iterations = r.trace_iterations;
      all.trace_wrist_cm.assign(r.trace_wrist_cm.size(), 0.0);
      all.trace_joint_angle_deg.assign(r.trace_joint_angle_deg.size(), 0.0);
      all.methods = r.methods;
      for (auto& m : all.methods)
        for (auto& [mode, mr] : m.modes) {
          mr = ModeResult();
          mr.poses.resize(0, session.layout.num_dofs());
        }
      all.num_train_frames = r.num_train_frames;
      all.train_combination_frames = r.train_combination_frames;
    }
    const double w = static_cast<double>(std::min<std::size_t>(r.frames.size(), static_cast<std::size_t>(options.trace_frames)));
    for (std::size_t i = 0; i < r.trace_wrist_cm.size() && i < all.trace_wrist_cm.size(); ++i) {
      all.trace_wrist_cm[i] += w * r.trace_wrist_cm[i];
      all.trace_joint_angle_deg[i] += w * r.trace_joint_angle_deg[i];
    }
    trace_weight.push_back(w);
    for (std::size_t k = 0; k < r.frames.size(); ++k) {
      all.frames.push_back(test_rows[static_cast<std::size_t>(r.frames[k])]);
      all.num_contacts.push_back(r.num_contacts[k]);
      all.down_mask.push_back(r.down_mask[k]);
      all.trial.push_back(r.trial[k]);
      all.time_s.push_back(r.time_s[k]);
    }
    const Eigen::Index old_rows = all.truth.rows();
    all.truth.conservativeResize(old_rows + r.truth.rows(), Eigen::NoChange);
    all.truth.bottomRows(r.truth.rows()) = r.truth;
    all.skipped_too_few_contacts += r.skipped_too_few_contacts;
    all.skipped_unseen_combination += r.skipped_unseen_combination;
    for (const auto& [mask, count] : r.skipped_combination_frames) all.skipped_combination_frames[mask] += count;
    for (std::size_t m = 0; m < r.methods.size(); ++m) {
      MethodResult& dst = all.methods[m];
      dst.relabels_streaming += r.methods[m].relabels_streaming;
      if (fold == 0) {
        dst.time_per_pose_ms = r.methods[m].time_per_pose_ms;
        dst.time_per_frame_labelling_ms = r.methods[m].time_per_frame_labelling_ms;
      }
      for (const auto& [mode, src] : r.methods[m].modes) {
        ModeResult& d = dst.modes[mode];
        d.wrist_cm.insert(d.wrist_cm.end(), src.wrist_cm.begin(), src.wrist_cm.end());
        d.joint_angle_deg.insert(d.joint_angle_deg.end(), src.joint_angle_deg.begin(), src.joint_angle_deg.end());
        d.label_correct.insert(d.label_correct.end(), src.label_correct.begin(), src.label_correct.end());
        const Eigen::Index rows = d.poses.rows();
        d.poses.conservativeResize(rows + src.poses.rows(), Eigen::NoChange);
        d.poses.bottomRows(src.poses.rows()) = src.poses;
      }
    }
  }
  double total_w = 0;
  for (double w : trace_weight) total_w += w;
  if (total_w > 0)
    for (std::size_t i = 0; i < all.trace_wrist_cm.size(); ++i) {
      all.trace_wrist_cm[i] /= total_w;
      all.trace_joint_angle_deg[i] /= total_w;
    }
  return all;
}

}  // namespace handpose::estimation
