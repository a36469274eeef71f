#include "handpose/core/threads.hpp"

#include <time.h>

#include <atomic>

namespace handpose {
namespace {
std::atomic<int> g_threads{1};
}
void SetThreadBudget(int threads) { g_threads = threads < 1 ? 1 : threads; }
int ThreadBudget() { return g_threads; }

double ProcessCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}
}  // namespace handpose
