/* handpose runtime C ABI: load a runtime file written by `handpose-export --format runtime`
 * (docs/runtime-format.md) and stream touch frames through it to get a hand pose (thesis
 * §4.2.2), or gaze / VR hand samples to get grasp likelihoods (§6.5.2, §7.2). Plain C99;
 * opaque handles; every call returns an hp_status, and hp_last_error() gives the message of
 * this thread's last failing call. Poses: one double per DOF (hp_model_dof_name), root
 * translation = wrist in the tablet frame T in cm, angles in rad. */
#ifndef HANDPOSE_RUNTIME_H
#define HANDPOSE_RUNTIME_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#define HP_API __declspec(dllexport)
#else
#define HP_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

typedef enum hp_status {
  HP_OK = 0,
  HP_NO_CONTACTS = 1,         /* informational: empty frame, pose buffer untouched */
  HP_ERR_ARGUMENT = -1,       /* null pointer, buffer too small, bad enum value */
  HP_ERR_IO = -2,             /* file missing or unreadable */
  HP_ERR_FORMAT = -3,         /* bad magic, malformed or missing record */
  HP_ERR_TRUNCATED = -4,      /* file shorter than its header/records say */
  HP_ERR_VERSION = -5,        /* written by a newer format version */
  HP_ERR_CHECKSUM = -6,       /* CRC-32 mismatch: corrupted file */
  HP_ERR_INPUT = -7,          /* bad frame: NaN position, > 5 contacts, duplicate ids */
  HP_ERR_KIND = -8,           /* model of another kind */
  HP_ERR_INTERNAL = -9
} hp_status;

typedef enum hp_units {
  HP_UNITS_INCHES = 0,     /* view inches from the screen's top-left corner (default) */
  HP_UNITS_PIXELS = 1,     /* raw device pixels (the model's device geometry converts) */
  HP_UNITS_NORMALIZED = 2  /* raw [0,1]^2, e.g. TUIO */
} hp_units;

enum { HP_MAX_CONTACTS = 5, HP_KIND_ESTIMATION = 1, HP_KIND_GRASP_PREDICTION = 2 };

typedef struct hp_model hp_model;         /* immutable, shareable between threads */
typedef struct hp_estimator hp_estimator; /* streaming state; calls on one handle are serialised */
typedef struct hp_predictor hp_predictor; /* streaming grasp prediction state; calls serialised */

typedef enum hp_prediction_mode {
  HP_PREDICT_WINDOWED = 0, /* the trained model: LSTM over the last L samples (L steps per frame) */
  HP_PREDICT_STREAMING = 1 /* LSTM state carried from frame to frame (one step per frame) */
} hp_prediction_mode;

typedef struct hp_contact {
  int64_t id; /* device touch id; -1 if unknown (relabels every frame) */
  double x, y;
} hp_contact;

typedef struct hp_frame_info {
  int32_t num_contacts;
  int32_t relabelled;           /* 1: finger labels were recomputed in this frame */
  int32_t candidates;           /* finger assignments tested in this frame */
  int32_t frames_since_relabel;
  double confidence;            /* labelling margin 1 - d1/d2 of the last relabel, in [0, 1] */
  double label_distance_sq;     /* d1: squared distance of the chosen pose to the database */
  int8_t finger[HP_MAX_CONTACTS]; /* finger of each input contact: 0 thumb .. 4 little */
} hp_frame_info;

HP_API const char* hp_version(void);
HP_API uint32_t hp_format_version(void);         /* newest runtime-file version this library reads */
HP_API const char* hp_status_name(hp_status status);
HP_API const char* hp_last_error(void);          /* thread-local; "" after a successful call */

HP_API hp_status hp_model_load(const char* path, hp_model** out);
HP_API hp_status hp_model_load_memory(const void* data, size_t size, hp_model** out);
HP_API void hp_model_free(hp_model* model);      /* safe with estimators alive (reference counted) */
HP_API int hp_model_kind(const hp_model* model); /* HP_KIND_*, or -1 for NULL */
/* Estimation: the pose DOFs; grasp prediction: the DOFs of the grasp pose templates (0: none). */
HP_API int hp_model_num_dofs(const hp_model* model);
HP_API const char* hp_model_dof_name(const hp_model* model, int dof); /* NULL when out of range */
/* Grasp prediction (-1 / NULL for estimation models): classes (0 = idle), the per-frame input
 * channels in order (gaze: gaze_rel_x_px, gaze_rel_y_px, gaze_valid; VR: hand 24 + gaze 3, mm)
 * and the window length L of the trained model. */
HP_API int hp_model_num_classes(const hp_model* model);
HP_API const char* hp_model_class_name(const hp_model* model, int index);
HP_API int hp_model_num_channels(const hp_model* model);
HP_API const char* hp_model_channel_name(const hp_model* model, int index);
HP_API int hp_model_sequence_length(const hp_model* model);
/* The stored grasp pose template of class class_index (§8: the pre-animated hand pose of a
 * grasp), hp_model_num_dofs() values in the order of hp_model_dof_name. HP_ERR_ARGUMENT for a
 * NULL model or pose, an estimation model, a model exported without templates, a class index
 * outside 0..hp_model_num_classes()-1 or a short buffer (pose then untouched). */
HP_API hp_status hp_model_grasp_template(const hp_model* model, int class_index, double* pose, int pose_capacity);

HP_API hp_status hp_estimator_create(const hp_model* model, hp_estimator** out);
HP_API void hp_estimator_free(hp_estimator* estimator);
/* units: one of the hp_units codes, passed as int (an out-of-range value from an FFI is an
 * error code here, not undefined behaviour). */
HP_API hp_status hp_estimator_set_units(hp_estimator* estimator, int units);
HP_API hp_status hp_estimator_reset(hp_estimator* estimator);
/* One touch frame: writes hp_model_num_dofs() values to pose (capacity pose_capacity).
 * info may be NULL. No heap allocation after hp_estimator_create. */
HP_API hp_status hp_estimator_update(hp_estimator* estimator, const hp_contact* contacts, int num_contacts,
                                     double* pose, int pose_capacity, hp_frame_info* info);

/* mode: an hp_prediction_mode (an int, so that any value from an FFI is a defined call). */
HP_API hp_status hp_predictor_create(const hp_model* model, int mode, hp_predictor** out);
HP_API void hp_predictor_free(hp_predictor* predictor);
HP_API hp_status hp_predictor_reset(hp_predictor* predictor); /* a new trial: empty window, zero state */
/* One frame: sample holds hp_model_num_channels() raw values (a frame without gaze: valid 0,
 * the other gaze channels are ignored); writes hp_model_num_classes() likelihoods (softmax).
 * HP_ERR_INPUT for NaN in a used channel, a validity flag not 0/1 or a wrong channel count
 * (the state is unchanged then). No heap allocation after hp_predictor_create. */
HP_API hp_status hp_predictor_update(hp_predictor* predictor, const float* sample, int num_channels,
                                     float* likelihoods, int likelihoods_capacity);
/* The hand pose for the prediction (§8): the grasp templates blended by the last likelihoods
 * (hp_model_num_dofs() values; HP_ERR_ARGUMENT without templates or before the first update). */
HP_API hp_status hp_predictor_grasp_pose(hp_predictor* predictor, double* pose, int pose_capacity);

#ifdef __cplusplus
}
#endif

#endif /* HANDPOSE_RUNTIME_H */
