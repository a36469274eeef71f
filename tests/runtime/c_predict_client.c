/* A C99 client of libhandpose_runtime.so for grasp prediction, as an application would use it.
 * Usage: runtime_c_predict_client MODEL windowed|streaming SAMPLES OUT
 * SAMPLES: one frame per line with hp_model_num_channels() numbers ("nan" allowed), or the
 * word "reset" (a new trial). OUT: a header "# classes C name..." then one line per frame:
 * "status likelihood..." (%.9g), with "# message" after a refused frame.
 * Exits 0 when every line was processed, 2 when the model does not load or is of another kind. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "handpose_runtime.h"

int main(int argc, char** argv) {
  hp_model* model = NULL;
  hp_predictor* pred = NULL;
  FILE* in = NULL;
  FILE* out = NULL;
  float* sample = NULL;
  float* like = NULL;
  int channels, classes, c, rc = 0;
  char word[64];
  hp_status s;
  if (argc != 5) {
    fprintf(stderr, "usage: %s MODEL windowed|streaming SAMPLES OUT\n", argv[0]);
    return 64;
  }
  s = hp_model_load(argv[1], &model);
  if (s != HP_OK) {
    fprintf(stderr, "load failed: %s (%d): %s\n", hp_status_name(s), (int)s, hp_last_error());
    return 2;
  }
  s = hp_predictor_create(model, strcmp(argv[2], "streaming") == 0 ? HP_PREDICT_STREAMING : HP_PREDICT_WINDOWED, &pred);
  if (s != HP_OK) {
    fprintf(stderr, "create failed: %s (%d): %s\n", hp_status_name(s), (int)s, hp_last_error());
    hp_model_free(model);
    return 2;
  }
  channels = hp_model_num_channels(model);
  classes = hp_model_num_classes(model);
  sample = (float*)calloc((size_t)channels, sizeof(float));
  like = (float*)calloc((size_t)classes, sizeof(float));
  in = fopen(argv[3], "r");
  out = fopen(argv[4], "w");
  if (sample == NULL || like == NULL || in == NULL || out == NULL) {
    fprintf(stderr, "cannot open samples or output\n");
    rc = 3;
    goto done;
  }
  fprintf(out, "# classes %d", classes);
  for (c = 0; c < classes; ++c) fprintf(out, " %s", hp_model_class_name(model, c));
  fprintf(out, "\n");
  while (fscanf(in, "%63s", word) == 1) {
    if (strcmp(word, "reset") == 0) {
      hp_predictor_reset(pred);
      continue;
    }
    sample[0] = strtof(word, NULL);
    for (c = 1; c < channels; ++c) {
      if (fscanf(in, "%63s", word) != 1) {
        rc = 4;
        goto done;
      }
      sample[c] = strtof(word, NULL);
    }
    s = hp_predictor_update(pred, sample, channels, like, classes);
    fprintf(out, "%d", (int)s);
    for (c = 0; c < classes; ++c) fprintf(out, " %.9g", s == HP_OK ? (double)like[c] : 0.0);
    if (s < 0) fprintf(out, " # %s", hp_last_error());
    fprintf(out, "\n");
  }
done:
  if (in) fclose(in);
  if (out) fclose(out);
  free(sample);
  free(like);
  hp_predictor_free(pred);
  hp_model_free(model);
  return rc;
}
