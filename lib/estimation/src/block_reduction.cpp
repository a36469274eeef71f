#include "block_reduction.hpp"

#include <map>
#include <vector>

#include <Eigen/QR>

namespace handpose::estimation::detail {

namespace {

// The variables of each feature in ExpandFeatures' order: {}, {i}, {i, j} (i <= j), ...
std::vector<std::vector<int>> Monomials(Encoding encoding, int n) {
  const int degree = EncodingDegree(encoding);
  std::vector<std::vector<int>> out{{}};
  for (int i = 0; i < n; ++i) out.push_back({i});
  if (degree >= 2)
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j) out.push_back({i, j});
  if (degree >= 3)
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j)
        for (int l = j; l < n; ++l) out.push_back({i, j, l});
  return out;
}

}  // namespace

ReducedSystem ReduceByContactBlocks(Encoding encoding, const Eigen::MatrixXd& inputs, const Eigen::MatrixXd& targets) {
  const int n_in = static_cast<int>(inputs.cols());
  const auto monomials = Monomials(encoding, n_in);
  const Eigen::Index f = static_cast<Eigen::Index>(monomials.size());
  // Blocks: rows with the same contact flags (the last five inputs; all inputs if fewer).
  const int flags_from = n_in >= kNumInputs ? n_in - 5 : 0;
  std::map<std::vector<double>, std::vector<Eigen::Index>> blocks;
  for (Eigen::Index r = 0; r < inputs.rows(); ++r) {
    std::vector<double> key;
    key.reserve(static_cast<std::size_t>(n_in - flags_from));
    for (int v = flags_from; v < n_in; ++v) key.push_back(inputs(r, v));
    blocks[key].push_back(r);
  }
  std::vector<Eigen::MatrixXd> s_parts, c_parts;
  Eigen::Index total = 0;
  for (const auto& [key, rows] : blocks) {
    const Eigen::Index n = static_cast<Eigen::Index>(rows.size());
    // Inputs constant over the block (exactly: the lifted value, the flags, a zero origin).
    std::vector<bool> constant(static_cast<std::size_t>(n_in), true);
    for (int v = 0; v < n_in; ++v) {
      const double first = inputs(rows[0], v);
      for (Eigen::Index k = 1; k < n && constant[static_cast<std::size_t>(v)]; ++k)
        constant[static_cast<std::size_t>(v)] = inputs(rows[static_cast<std::size_t>(k)], v) == first;
    }
    // Feature k = scale[k] x distinct monomial column[k] of the varying inputs (-1: zero).
    std::map<std::vector<int>, Eigen::Index> distinct;
    std::vector<std::vector<int>> distinct_vars;
    std::vector<Eigen::Index> column(static_cast<std::size_t>(f), -1);
    std::vector<double> scale(static_cast<std::size_t>(f), 0.0);
    for (Eigen::Index k = 0; k < f; ++k) {
      double c = 1.0;
      std::vector<int> vars;
      for (int v : monomials[static_cast<std::size_t>(k)]) {
        if (constant[static_cast<std::size_t>(v)]) c *= inputs(rows[0], v);
        else vars.push_back(v);
      }
      if (c == 0.0) continue;
      auto [it, added] = distinct.try_emplace(vars, static_cast<Eigen::Index>(distinct_vars.size()));
      if (added) distinct_vars.push_back(vars);
      column[static_cast<std::size_t>(k)] = it->second;
      scale[static_cast<std::size_t>(k)] = c;
    }
    const Eigen::Index p = static_cast<Eigen::Index>(distinct_vars.size());
    Eigen::MatrixXd b(n, targets.cols());
    for (Eigen::Index i = 0; i < n; ++i) b.row(i) = targets.row(rows[static_cast<std::size_t>(i)]);
    Eigen::MatrixXd basis(n, p);  // the block's distinct columns
    for (Eigen::Index j = 0; j < p; ++j)
      for (Eigen::Index i = 0; i < n; ++i) {
        double m = 1.0;
        for (int v : distinct_vars[static_cast<std::size_t>(j)]) m *= inputs(rows[static_cast<std::size_t>(i)], v);
        basis(i, j) = m;
      }
    Eigen::MatrixXd r_small;  // m x p with m = min(n, p): R of the block (or the block itself)
    Eigen::MatrixXd c_small;
    if (n > p) {
      Eigen::HouseholderQR<Eigen::MatrixXd> qr(basis);
      r_small = qr.matrixQR().topRows(p).triangularView<Eigen::Upper>();
      b.applyOnTheLeft(qr.householderQ().adjoint());
      c_small = b.topRows(p);
    } else {
      r_small = std::move(basis);
      c_small = std::move(b);
    }
    Eigen::MatrixXd s_block = Eigen::MatrixXd::Zero(r_small.rows(), f);
    for (Eigen::Index k = 0; k < f; ++k)
      if (column[static_cast<std::size_t>(k)] >= 0)
        s_block.col(k) = scale[static_cast<std::size_t>(k)] * r_small.col(column[static_cast<std::size_t>(k)]);
    total += s_block.rows();
    s_parts.push_back(std::move(s_block));
    c_parts.push_back(std::move(c_small));
  }
  ReducedSystem out;
  out.s.resize(total, f);
  out.c.resize(total, targets.cols());
  Eigen::Index at = 0;
  for (std::size_t g = 0; g < s_parts.size(); ++g) {
    out.s.middleRows(at, s_parts[g].rows()) = s_parts[g];
    out.c.middleRows(at, c_parts[g].rows()) = c_parts[g];
    at += s_parts[g].rows();
  }
  return out;
}

}  // namespace handpose::estimation::detail
