// Test-only grasp-prediction runtime models with random weights (no training side), and a
// plain double-precision reference of the network written from the formulas (loops, no
// ring buffer, no cached projections): LSTM (PyTorch gates i, f, g, o) over a given window
// from the zero state, ReLU dense head, softmax.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "handpose/runtime/grasp_model.hpp"

namespace handpose::runtime::test {

inline GraspModelData MakeGraspModel(std::uint64_t seed, int channels = 3, int hidden = 8, int layers = 1,
                                     int window = 5, bool gaze = true, bool templates = false) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  auto random = [&](Eigen::Index r, Eigen::Index c, float scale) {
    MatrixRf m(r, c);
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = scale * normal(rng);
    return m;
  };
  GraspModelData m;
  m.network = gaze ? "gaze" : "vr-combined";
  m.class_names = {"idle", "power", "precision"};
  for (int c = 0; c < channels; ++c) m.channel_names.push_back("ch" + std::to_string(c));
  m.mean = Eigen::VectorXf(channels);
  m.stddev = Eigen::VectorXf(channels);
  for (int c = 0; c < channels; ++c) {
    m.mean[c] = 10.0f * normal(rng);
    m.stddev[c] = 2.0f + std::abs(normal(rng));
  }
  if (gaze) {
    m.valid_channel = channels - 1;
    m.mean[channels - 1] = 0.0f;
    m.stddev[channels - 1] = 1.0f;
  }
  m.sequence_length = window;
  int in = channels;
  for (int l = 0; l < layers; ++l) {
    LstmLayerData L;
    L.w_ih = random(4 * hidden, in, 0.6f);
    L.w_hh = random(4 * hidden, hidden, 0.5f);
    L.b_ih = random(4 * hidden, 1, 0.3f);
    L.b_hh = random(4 * hidden, 1, 0.3f);
    m.lstm.push_back(L);
    in = hidden;
  }
  for (int out : {6, 3}) {
    DenseLayerData d;
    d.weight = random(out, in, 0.8f);
    d.bias = random(out, 1, 0.2f);
    m.dense.push_back(d);
    in = out;
  }
  if (templates) {
    m.template_dof_names = {"root_rz", "index_mcp_flex", "thumb_cmc_abd"};
    m.template_wraps = {1, 0, 0};
    m.templates.resize(3, 3);
    m.templates << 3.0, -3.0, 0.5,  // yaw near +-pi for the circular blend
        0.0, 1.2, 0.4,              //
        0.1, 0.3, 0.9;
  }
  m.provenance = {"tool=test"};
  return m;
}

// Reference: likelihoods after the LSTM ran over `window` (raw samples, oldest first).
inline std::vector<double> ReferenceLikelihoods(const GraspModelData& m, const std::vector<std::vector<float>>& window) {
  const auto sigmoid = [](double x) { return 1.0 / (1.0 + std::exp(-x)); };
  std::vector<std::vector<double>> seq;
  for (const auto& s : window) {
    std::vector<double> z(s.size(), 0.0);
    const bool valid = m.valid_channel < 0 || s[static_cast<std::size_t>(m.valid_channel)] == 1.0f;
    if (valid)
      for (std::size_t c = 0; c < s.size(); ++c) z[c] = (double(s[c]) - m.mean[Eigen::Index(c)]) / m.stddev[Eigen::Index(c)];
    seq.push_back(z);
  }
  for (const auto& L : m.lstm) {
    const int H = L.hidden();
    std::vector<double> h(H, 0.0), c(H, 0.0);
    std::vector<std::vector<double>> out;
    for (const auto& x : seq) {
      std::vector<double> g(4 * H);
      for (int r = 0; r < 4 * H; ++r) {
        double v = L.b_ih[r] + L.b_hh[r];
        for (std::size_t k = 0; k < x.size(); ++k) v += L.w_ih(r, Eigen::Index(k)) * x[k];
        for (int k = 0; k < H; ++k) v += L.w_hh(r, k) * h[k];
        g[r] = v;
      }
      for (int k = 0; k < H; ++k) {
        c[k] = sigmoid(g[H + k]) * c[k] + sigmoid(g[k]) * std::tanh(g[2 * H + k]);
        h[k] = sigmoid(g[3 * H + k]) * std::tanh(c[k]);
      }
      out.push_back(h);
    }
    seq = out;
  }
  std::vector<double> a = seq.back();
  for (std::size_t l = 0; l < m.dense.size(); ++l) {
    const auto& d = m.dense[l];
    std::vector<double> y(static_cast<std::size_t>(d.weight.rows()));
    for (Eigen::Index r = 0; r < d.weight.rows(); ++r) {
      double v = d.bias[r];
      for (Eigen::Index k = 0; k < d.weight.cols(); ++k) v += d.weight(r, k) * a[static_cast<std::size_t>(k)];
      y[static_cast<std::size_t>(r)] = (l + 1 < m.dense.size()) ? std::max(0.0, v) : v;
    }
    a = y;
  }
  double top = a[0], sum = 0;
  for (double v : a) top = std::max(top, v);
  for (double& v : a) sum += (v = std::exp(v - top));
  for (double& v : a) v /= sum;
  return a;
}

// Random raw samples around the model's means; gaze frames invalid with probability 0.2
// (their x, y then NaN: they must be ignored).
inline std::vector<std::vector<float>> RandomSamples(const GraspModelData& m, int count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<std::vector<float>> out;
  for (int i = 0; i < count; ++i) {
    std::vector<float> s(static_cast<std::size_t>(m.num_channels()));
    for (int c = 0; c < m.num_channels(); ++c) s[std::size_t(c)] = m.mean[c] + 1.5f * m.stddev[c] * normal(rng);
    if (m.valid_channel >= 0) {
      const bool valid = u(rng) > 0.2f;
      s[std::size_t(m.valid_channel)] = valid ? 1.0f : 0.0f;
      if (!valid)
        for (int c = 0; c < m.num_channels(); ++c)
          if (c != m.valid_channel) s[std::size_t(c)] = std::nanf("");
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace handpose::runtime::test
