#include "handpose/eval/splits.hpp"

#include <algorithm>
#include <map>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/io/formats.hpp"
#include "samples_source.hpp"

namespace handpose::eval {
namespace {

using nlohmann::json;

using io::kFoldsFormat;
using io::kFoldsVersion;


// Trials that have at least one frame, in trial-index order.
std::vector<io::TrialSpan> NonEmptySpans(const io::GraspSamples& s) {
  std::vector<io::TrialSpan> spans = io::TrialSpans(s);
  std::sort(spans.begin(), spans.end(), [](const auto& a, const auto& b) { return a.trial < b.trial; });
  return spans;
}

Fold MakeFold(const io::GraspSamples& s, const std::vector<io::TrialSpan>& spans, const std::string& name,
              const std::vector<bool>& test_trial) {
  Fold f;
  f.name = name;
  for (const auto& span : spans) {
    const std::string& trial = s.trial_names[static_cast<std::size_t>(span.trial)];
    (test_trial[static_cast<std::size_t>(span.trial)] ? f.test_trials : f.train_trials).push_back(trial);
  }
  std::sort(f.test_trials.begin(), f.test_trials.end());
  std::sort(f.train_trials.begin(), f.train_trials.end());
  return f;
}

}  // namespace

SplitKind ParseSplitKind(const std::string& name) {
  if (name == "object") return SplitKind::kObject;
  if (name == "subject") return SplitKind::kSubject;
  if (name == "trial") return SplitKind::kTrial;
  if (name == "kfold") return SplitKind::kKFold;
  throw UsageError(fmt::format("unknown split '{}' (expected object, subject, trial or kfold)", name));
}

std::string SplitName(SplitKind kind) {
  switch (kind) {
    case SplitKind::kObject: return "object";
    case SplitKind::kSubject: return "subject";
    case SplitKind::kTrial: return "trial";
    case SplitKind::kKFold: return "kfold";
  }
  return "?";
}

FoldPlan MakeFolds(const io::GraspSamples& s, const SplitOptions& options) {
  io::ValidateGraspSamples(s);
  const std::vector<io::TrialSpan> spans = NonEmptySpans(s);
  if (spans.size() < 2)
    throw InputError::At(SourceOf(s), "/trials", "at least two trials to cross-validate", std::to_string(spans.size()));
  FoldPlan plan;
  plan.kind = options.kind;
  const std::size_t num_trials = s.trial_names.size();

  // Group id of every trial: the held-out unit of the split.
  std::vector<int> group(num_trials, -1);
  std::vector<std::string> group_names;
  switch (options.kind) {
    case SplitKind::kSubject:
      for (const auto& span : spans) group[static_cast<std::size_t>(span.trial)] = s.subject[static_cast<std::size_t>(span.begin)];
      group_names = s.subject_names;
      break;
    case SplitKind::kObject:
      for (const auto& span : spans) {
        const std::int32_t object = s.object[static_cast<std::size_t>(span.begin)];
        for (std::int64_t r = span.begin; r < span.end; ++r)
          if (s.object[static_cast<std::size_t>(r)] != object)
            throw InputError::At(SourceOf(s), fmt::format("trial '{}' row {}", s.trial_names[static_cast<std::size_t>(span.trial)], r),
                                 "one object per trial for a leave-one-object-out split",
                                 fmt::format("objects '{}' and '{}'", s.object_names[static_cast<std::size_t>(object)],
                                             s.object_names[static_cast<std::size_t>(s.object[static_cast<std::size_t>(r)])]));
        group[static_cast<std::size_t>(span.trial)] = object;
      }
      group_names = s.object_names;
      break;
    case SplitKind::kTrial:
      for (const auto& span : spans) group[static_cast<std::size_t>(span.trial)] = span.trial;
      group_names = s.trial_names;
      break;
    case SplitKind::kKFold: {
      if (options.k < 2 || static_cast<std::size_t>(options.k) > spans.size())
        throw UsageError(fmt::format("kfold needs 2 <= k <= {} (trials), got k = {}", spans.size(), options.k));
      plan.k = options.k;
      plan.seed = options.seed;
      std::vector<std::int32_t> order;
      for (const auto& span : spans) order.push_back(span.trial);
      // Fisher-Yates from our own Rng: std::shuffle's draws are implementation defined.
      Rng rng = Rng::Derive(options.seed, 0x6b666f6c64ULL);
      for (std::size_t i = order.size(); i > 1; --i)
        std::swap(order[i - 1], order[static_cast<std::size_t>(rng.UniformInt(0, static_cast<int>(i) - 1))]);
      for (std::size_t i = 0; i < order.size(); ++i)
        group[static_cast<std::size_t>(order[i])] = static_cast<int>(i % static_cast<std::size_t>(options.k));
      for (int f = 0; f < options.k; ++f) group_names.push_back(fmt::format("fold-{}", f + 1));
      break;
    }
  }

  std::set<int> used;
  for (const auto& span : spans) used.insert(group[static_cast<std::size_t>(span.trial)]);
  if (used.size() < 2)
    throw InputError::At(SourceOf(s), "", fmt::format("at least two {} groups for a {} split", SplitName(options.kind), SplitName(options.kind)),
                         std::to_string(used.size()));
  for (const int g : used) {
    std::vector<bool> test(num_trials, false);
    for (std::size_t t = 0; t < num_trials; ++t) test[t] = group[t] == g;
    plan.folds.push_back(MakeFold(s, spans, group_names[static_cast<std::size_t>(g)], test));
  }
  return plan;
}

std::vector<bool> TrialMask(const io::GraspSamples& s, const std::vector<std::string>& trial_names) {
  std::map<std::string, std::size_t> index;
  for (std::size_t t = 0; t < s.trial_names.size(); ++t) index[s.trial_names[t]] = t;
  std::vector<bool> mask(s.trial_names.size(), false);
  for (const auto& name : trial_names) {
    const auto it = index.find(name);
    if (it == index.end()) throw InputError::At(SourceOf(s), "/trials/names", fmt::format("a trial named '{}' (from the fold plan)", name), "none");
    mask[it->second] = true;
  }
  return mask;
}

void CheckFoldPlan(const FoldPlan& plan, const io::GraspSamples& s, const std::string& source) {
  const std::vector<io::TrialSpan> spans = NonEmptySpans(s);
  std::set<std::string> all;
  for (const auto& span : spans) all.insert(s.trial_names[static_cast<std::size_t>(span.trial)]);
  if (plan.folds.empty()) throw InputError::At(source, "folds", "at least one fold", "none");
  std::map<std::string, int> tested;
  for (const auto& fold : plan.folds) {
    std::set<std::string> test(fold.test_trials.begin(), fold.test_trials.end());
    std::set<std::string> train(fold.train_trials.begin(), fold.train_trials.end());
    if (test.empty()) throw InputError::At(source, "fold '" + fold.name + "'", "at least one test trial", "none");
    if (train.empty()) throw InputError::At(source, "fold '" + fold.name + "'", "at least one training trial", "none");
    for (const auto& t : test) {
      if (train.count(t)) throw InputError::At(source, "fold '" + fold.name + "'", "disjoint test and training trials", "'" + t + "' in both");
      if (!all.count(t)) throw InputError::At(source, "fold '" + fold.name + "'", "trials of the data", "unknown trial '" + t + "'");
      ++tested[t];
    }
    for (const auto& t : train)
      if (!all.count(t)) throw InputError::At(source, "fold '" + fold.name + "'", "trials of the data", "unknown trial '" + t + "'");
    if (test.size() + train.size() != all.size())
      throw InputError::At(source, "fold '" + fold.name + "'", fmt::format("test + train covering all {} trials", all.size()),
                           std::to_string(test.size() + train.size()));
  }
  for (const auto& t : all) {
    const int n = tested.count(t) ? tested[t] : 0;
    if (n != 1) throw InputError::At(source, "trial '" + t + "'", "tested in exactly one fold", std::to_string(n));
  }
}

void WriteFoldPlan(const std::filesystem::path& path, const FoldPlan& plan) {
  json j = {{"format", kFoldsFormat}, {"format_version", kFoldsVersion}, {"split", SplitName(plan.kind)},
            {"k", plan.k}, {"seed", plan.seed}, {"folds", json::array()}};
  for (const auto& f : plan.folds)
    j["folds"].push_back({{"name", f.name}, {"test_trials", f.test_trials}, {"train_trials", f.train_trials}});
  WriteFileAtomic(path, j.dump(2) + "\n");
}

FoldPlan ReadFoldPlan(const std::filesystem::path& path) {
  const std::string file = path.string();
  json j;
  try {
    j = json::parse(ReadFile(path));
  } catch (const json::parse_error& e) {
    throw InputError::At(file, "", "JSON", e.what());
  }
  if (!j.is_object() || j.value("format", "") != kFoldsFormat)
    throw InputError::At(file, "format", std::string("\"") + kFoldsFormat + "\"", j.is_object() && j.contains("format") ? j["format"].dump() : "none");
  if (j.value("format_version", 0) != kFoldsVersion)
    throw InputError::At(file, "format_version", std::to_string(kFoldsVersion), j.contains("format_version") ? j["format_version"].dump() : "none");
  FoldPlan plan;
  try {
    plan.kind = ParseSplitKind(j.at("split").get<std::string>());
    plan.k = j.value("k", 0);
    plan.seed = j.value("seed", std::uint64_t{1});
    for (const auto& f : j.at("folds")) {
      Fold fold;
      fold.name = f.at("name").get<std::string>();
      fold.test_trials = f.at("test_trials").get<std::vector<std::string>>();
      fold.train_trials = f.at("train_trials").get<std::vector<std::string>>();
      plan.folds.push_back(std::move(fold));
    }
  } catch (const json::exception& e) {
    throw InputError::At(file, "folds", "split, folds[{name, test_trials, train_trials}]", e.what());
  } catch (const UsageError& e) {
    throw InputError::At(file, "split", "object|subject|trial|kfold", e.what());
  }
  return plan;
}

}  // namespace handpose::eval
