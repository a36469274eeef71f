#include "handpose/runtime/streaming_predictor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>

namespace handpose::runtime {

StreamingPredictor::StreamingPredictor(std::shared_ptr<const GraspModel> model, PredictionMode mode)
    : model_(std::move(model)), mode_(mode) {
  if (!model_) throw RuntimeError(Status::kInvalidArgument, "StreamingPredictor: null model");
  const auto& d = model_->data();
  const int L = d.sequence_length;
  const int h0 = d.lstm[0].hidden();
  int widest = 0;
  for (const auto& layer : d.lstm) {
    h_.push_back(Eigen::VectorXf::Zero(layer.hidden()));
    c_.push_back(Eigen::VectorXf::Zero(layer.hidden()));
    widest = std::max(widest, layer.hidden());
  }
  z_.resize(d.num_channels());
  gates_.resize(4 * widest);
  proj_.resize(4 * widest);
  if (mode_ == PredictionMode::kWindowed) {
    projected_.resize(4 * h0, L);
    if (d.lstm.size() > 1) {
      layer_out_.resize(widest, L);
      layer_in_.resize(widest, L);
    }
  }
  int dense_widest = 0;
  for (const auto& layer : d.dense) dense_widest = std::max(dense_widest, static_cast<int>(layer.weight.rows()));
  act_a_.resize(dense_widest);
  act_b_.resize(dense_widest);
  probs_ = Eigen::VectorXf::Zero(d.num_classes());
}

Status StreamingPredictor::Fail(Status status, const char* format, ...) {
  va_list args;
  va_start(args, format);
  std::vsnprintf(error_, sizeof(error_), format, args);
  va_end(args);
  return status;
}

void StreamingPredictor::Reset() {
  frames_ = 0;
  head_ = 0;
  for (auto& h : h_) h.setZero();
  for (auto& c : c_) c.setZero();
  probs_.setZero();
}

// PyTorch's cell (gates i, f, g, o): c' = f c + i g, h' = o tanh(c'). `projected_input` holds
// W_ih x + b_ih + b_hh (4H).
void StreamingPredictor::Step(const LstmLayerData& layer, const float* projected_input, Eigen::VectorXf& h,
                              Eigen::VectorXf& c) {
  const Eigen::Index H = layer.hidden();
  auto gates = gates_.head(4 * H);
  gates.noalias() = layer.w_hh * h;
  gates += Eigen::Map<const Eigen::VectorXf>(projected_input, 4 * H);
  // Vectorised activations: 5H transcendentals per step would otherwise cost more than the
  // matrix-vector product (Eigen's float logistic/tanh are accurate to a few ulp).
  gates.head(2 * H).array() = gates.head(2 * H).array().logistic();  // i, f
  gates.segment(2 * H, H).array() = gates.segment(2 * H, H).array().tanh();  // g
  gates.tail(H).array() = gates.tail(H).array().logistic();  // o
  c.array() = gates.segment(H, H).array() * c.array() + gates.head(H).array() * gates.segment(2 * H, H).array();
  h.array() = gates.tail(H).array() * c.array().tanh();
}

void StreamingPredictor::Head(const Eigen::VectorXf& h) {
  const auto& dense = model_->data().dense;
  const float* in = h.data();
  Eigen::Index in_size = h.size();
  Eigen::VectorXf* out = &act_a_;
  for (std::size_t l = 0; l < dense.size(); ++l) {
    const auto& layer = dense[l];
    const Eigen::Index n = layer.weight.rows();
    auto y = out->head(n);
    y.noalias() = layer.weight * Eigen::Map<const Eigen::VectorXf>(in, in_size);
    y += layer.bias;
    if (l + 1 < dense.size()) y = y.cwiseMax(0.0f);
    in = out->data();
    in_size = n;
    out = out == &act_a_ ? &act_b_ : &act_a_;
  }
  const Eigen::Map<const Eigen::VectorXf> logits(in, in_size);
  const float top = logits.maxCoeff();
  probs_ = (logits.array() - top).exp().matrix();
  probs_ /= probs_.sum();
}

Status StreamingPredictor::Update(const float* sample, int num_channels, float* likelihoods) {
  const auto& d = model_->data();
  if (sample == nullptr) return Fail(Status::kInvalidArgument, "predictor update: null sample");
  if (num_channels != d.num_channels())
    return Fail(Status::kInput, "predictor update: sample has %d channels, the %s model expects %d", num_channels,
                d.network.c_str(), d.num_channels());
  bool valid = true;
  if (d.valid_channel >= 0) {
    const float v = sample[d.valid_channel];
    if (v != 0.0f && v != 1.0f)
      return Fail(Status::kInput, "predictor update: channel %d (%s) must be 0 or 1, got %g", d.valid_channel,
                  d.channel_names[static_cast<std::size_t>(d.valid_channel)].c_str(), static_cast<double>(v));
    valid = v == 1.0f;
  }
  if (valid) {
    for (int k = 0; k < num_channels; ++k)
      if (!std::isfinite(sample[k]))
        return Fail(Status::kInput, "predictor update: channel %d (%s) is NaN or infinite", k,
                    d.channel_names[static_cast<std::size_t>(k)].c_str());
    for (int k = 0; k < num_channels; ++k) z_[k] = (sample[k] - d.mean[k]) / d.stddev[k];
  } else {
    z_.setZero();  // as training: a frame without gaze enters as zeros
  }
  const auto& first = d.lstm[0];
  const Eigen::Index H0 = first.hidden();
  if (mode_ == PredictionMode::kStreaming) {
    auto p = proj_.head(4 * H0);
    p.noalias() = first.w_ih * z_;
    p += model_->input_bias();
    Step(first, p.data(), h_[0], c_[0]);
    for (std::size_t l = 1; l < d.lstm.size(); ++l) {
      const auto& layer = d.lstm[l];
      auto q = proj_.head(4 * layer.hidden());
      q.noalias() = layer.w_ih * h_[l - 1];
      q += layer.b_ih;
      q += layer.b_hh;
      Step(layer, q.data(), h_[l], c_[l]);
    }
    Head(h_.back());
  } else {
    // The input projection of each sample is computed once and kept with it in the ring.
    const int L = d.sequence_length;
    head_ = static_cast<int>(frames_ % L);
    projected_.col(head_).noalias() = first.w_ih * z_;
    projected_.col(head_) += model_->input_bias();
    const int n = static_cast<int>(std::min<std::int64_t>(frames_ + 1, L));
    const int oldest = static_cast<int>((frames_ + 1 - n) % L);
    auto& h = h_[0];
    auto& c = c_[0];
    h.setZero();
    c.setZero();
    const bool deep = d.lstm.size() > 1;
    for (int k = 0; k < n; ++k) {
      Step(first, projected_.col((oldest + k) % L).data(), h, c);
      if (deep) layer_out_.col(k).head(H0) = h;
    }
    for (std::size_t l = 1; l < d.lstm.size(); ++l) {
      const auto& layer = d.lstm[l];
      const Eigen::Index Hl = layer.hidden(), Hp = d.lstm[l - 1].hidden();
      layer_in_.swap(layer_out_);
      h_[l].setZero();
      c_[l].setZero();
      for (int k = 0; k < n; ++k) {
        auto q = proj_.head(4 * Hl);
        q.noalias() = layer.w_ih * layer_in_.col(k).head(Hp);
        q += layer.b_ih;
        q += layer.b_hh;
        Step(layer, q.data(), h_[l], c_[l]);
        layer_out_.col(k).head(Hl) = h_[l];
      }
    }
    Head(h_.back());
  }
  ++frames_;
  if (likelihoods != nullptr) std::copy(probs_.data(), probs_.data() + probs_.size(), likelihoods);
  return Status::kOk;
}

Status StreamingPredictor::GraspPose(double* pose) const {
  const auto& d = model_->data();
  if (pose == nullptr) return Status::kInvalidArgument;
  if (d.templates.size() == 0 || frames_ == 0) return Status::kInvalidArgument;
  for (Eigen::Index r = 0; r < d.templates.rows(); ++r) {
    if (d.template_wraps[static_cast<std::size_t>(r)]) {
      double s = 0, co = 0;
      for (Eigen::Index c = 0; c < d.templates.cols(); ++c) {
        s += probs_[c] * std::sin(d.templates(r, c));
        co += probs_[c] * std::cos(d.templates(r, c));
      }
      pose[r] = std::atan2(s, co);
    } else {
      double v = 0;
      for (Eigen::Index c = 0; c < d.templates.cols(); ++c) v += probs_[c] * d.templates(r, c);
      pose[r] = v;
    }
  }
  return Status::kOk;
}

}  // namespace handpose::runtime
