// The process-wide thread budget set by --threads. Numeric code asks for it
// instead of using every core, so parallel fold processes do not oversubscribe.
#pragma once

namespace handpose {

void SetThreadBudget(int threads);  // < 1 means 1.
int ThreadBudget();

// CPU seconds used by this process so far, all threads (CLOCK_PROCESS_CPUTIME_ID). On a
// shared machine the figure a busy neighbour inflates least: fold logs and benchmarks
// report it beside wall time.
double ProcessCpuSeconds();

}  // namespace handpose
