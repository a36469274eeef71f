// libFuzzer target: the runtime model loader through the C ABI
// (hp_model_load_memory), which must answer every input with a status code.
#include "fuzz_target.hpp"
#include "handpose_runtime.h"

HANDPOSE_FUZZ_TARGET(runtime_model) {
  hp_model* model = nullptr;
  if (hp_model_load_memory(data, size, &model) == HP_OK) hp_model_free(model);
  return 0;
}
