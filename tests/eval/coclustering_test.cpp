// Spectral co-clustering (Dhillon 2001) recovers planted blocks exactly, agrees with
// sklearn.cluster.SpectralCoclustering, and its k-means is deterministic in the seed.
#include <algorithm>
#include <fstream>
#include <map>
#include <numeric>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/eval/coclustering.hpp"
#include "testing/testing.hpp"

namespace handpose::eval {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

// A 23 × 23 "confusion matrix" with 4 planted groups (sizes 7, 6, 5, 5) in shuffled order:
// large counts within a group, small ones across groups.
struct Planted {
  Eigen::MatrixXd a;
  std::vector<int> group;  // of every row (= column)
};

Planted MakePlanted(std::uint64_t seed) {
  const std::vector<int> sizes = {7, 6, 5, 5};
  std::vector<int> group;
  for (int g = 0; g < 4; ++g) group.insert(group.end(), static_cast<std::size_t>(sizes[static_cast<std::size_t>(g)]), g);
  Rng rng(seed);
  for (std::size_t i = group.size(); i > 1; --i) std::swap(group[i - 1], group[static_cast<std::size_t>(rng.UniformInt(0, static_cast<int>(i) - 1))]);
  const auto n = static_cast<Eigen::Index>(group.size());
  Planted p;
  p.group = group;
  p.a.resize(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j)
      p.a(i, j) = group[static_cast<std::size_t>(i)] == group[static_cast<std::size_t>(j)] ? rng.Uniform(20, 60) : rng.Uniform(0, 2);
  return p;
}

// True when the two labelings are the same partition (equal up to renaming the clusters).
bool SamePartition(const std::vector<int>& a, const std::vector<int>& b) {
  if (a.size() != b.size()) return false;
  std::map<int, int> ab, ba;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (ab.count(a[i]) && ab[a[i]] != b[i]) return false;
    if (ba.count(b[i]) && ba[b[i]] != a[i]) return false;
    ab[a[i]] = b[i];
    ba[b[i]] = a[i];
  }
  return true;
}

TEST(Cocluster, RecoversPlantedBlocks) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Planted p = MakePlanted(seed);
    const CoclusterResult r = SpectralCocluster(p.a, 4, seed);
    EXPECT_TRUE(SamePartition(r.row_labels, p.group)) << "seed " << seed;
    EXPECT_TRUE(SamePartition(r.column_labels, p.group)) << "seed " << seed;
    // Rows and columns of one planted group land in the same co-cluster.
    EXPECT_EQ(r.row_labels, r.column_labels) << "seed " << seed;
    EXPECT_EQ(r.row_embedding.cols(), 2);  // l = ceil(log2 4) singular vectors
  }
}

TEST(Cocluster, RectangularBlocksAndErrors) {
  // Rows 0-3 | 4-7 and columns 0-2 | 3-5: a bipartite block structure (documents × words).
  Eigen::MatrixXd a = Eigen::MatrixXd::Constant(8, 6, 0.1);
  a.topLeftCorner(4, 3).setConstant(5);
  a.bottomRightCorner(4, 3).setConstant(7);
  const CoclusterResult r = SpectralCocluster(a, 2, 1);
  EXPECT_TRUE(SamePartition(r.row_labels, {0, 0, 0, 0, 1, 1, 1, 1}));
  EXPECT_TRUE(SamePartition(r.column_labels, {0, 0, 0, 1, 1, 1}));
  EXPECT_EQ(r.row_labels[0], r.column_labels[0]);
  Eigen::MatrixXd negative = a;
  negative(1, 1) = -1;
  EXPECT_THROW(SpectralCocluster(negative, 2), Error);
  EXPECT_THROW(SpectralCocluster(a, 7), Error);
}

TEST(Cocluster, KMeansIsDeterministicAndFindsSeparatedClusters) {
  Eigen::MatrixXd p(9, 2);
  p << 0, 0, 0.1, 0, 0, 0.1, 5, 5, 5.1, 5, 5, 5.1, -5, 5, -5.1, 5, -5, 5.1;
  const KMeansResult a = KMeans(p, 3, 7), b = KMeans(p, 3, 7);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_TRUE(SamePartition(a.labels, {0, 0, 0, 1, 1, 1, 2, 2, 2}));
  // Inertia by hand: each cluster {c, c + (0.1, 0), c + (0, 0.1)}, centre c + (0.1/3, 0.1/3).
  const double per_cluster = 2 * std::pow(0.1 / 3, 2) + 2 * (std::pow(0.2 / 3, 2) + std::pow(0.1 / 3, 2));
  EXPECT_NEAR(a.inertia, 3 * per_cluster, 1e-9);
}

TEST(Cocluster, AgreesWithSklearn) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("sklearn");
  testing::TempDir dir;
  // Noisier blocks than above, so that the comparison is not trivial; one Python run for all
  // matrices (importing sklearn takes seconds).
  const std::vector<std::uint64_t> seeds = {4, 5, 6};
  std::vector<Planted> planted;
  std::string script = "import numpy as np\nfrom sklearn.cluster import SpectralCoclustering\n";
  for (const std::uint64_t seed : seeds) {
    Planted p = MakePlanted(seed);
    Rng rng(seed + 100);
    for (Eigen::Index i = 0; i < p.a.rows(); ++i)
      for (Eigen::Index j = 0; j < p.a.cols(); ++j) p.a(i, j) += rng.Uniform(0, 6);
    const auto file = dir / fmt::format("a{}.txt", seed);
    std::ofstream f(file);
    for (Eigen::Index i = 0; i < p.a.rows(); ++i) {
      for (Eigen::Index j = 0; j < p.a.cols(); ++j) f << fmt::format("{:.17g} ", p.a(i, j));
      f << '\n';
    }
    // sklearn's default randomized SVD; its 'arpack' path mis-orders the vectors in 1.2.
    script += fmt::format("m = SpectralCoclustering(n_clusters=4, random_state=0).fit(np.loadtxt('{}'))\n"
                          "print(' '.join(map(str, m.row_labels_)))\nprint(' '.join(map(str, m.column_labels_)))\n",
                          file.string());
    planted.push_back(p);
  }
  testing::WriteText(dir / "c.py", script);
  const auto res = testing::RunProcess({testing::DebianPython(), (dir / "c.py").string()});
  ASSERT_EQ(res.exit_code, 0) << res.err;
  std::istringstream in(res.out);
  for (std::size_t k = 0; k < seeds.size(); ++k) {
    const Planted& p = planted[k];
    std::vector<int> rows(static_cast<std::size_t>(p.a.rows())), cols(static_cast<std::size_t>(p.a.cols()));
    for (auto& v : rows) in >> v;
    for (auto& v : cols) in >> v;
    ASSERT_TRUE(in) << res.out;
    const CoclusterResult r = SpectralCocluster(p.a, 4, 1);
    EXPECT_TRUE(SamePartition(r.row_labels, rows)) << "seed " << seeds[k] << ": sklearn " << res.out;
    EXPECT_TRUE(SamePartition(r.column_labels, cols)) << "seed " << seeds[k];
    EXPECT_TRUE(SamePartition(r.row_labels, p.group)) << "seed " << seeds[k];
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::eval
