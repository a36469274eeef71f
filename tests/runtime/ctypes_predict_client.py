"""A Python client of libhandpose_runtime.so for grasp prediction that uses only ctypes (and
numpy to read text tables), as an application would.

usage: ctypes_predict_client.py LIB MODEL SAMPLES.csv REFERENCE.csv MODE TOLERANCE

SAMPLES.csv: one frame per row, "trial, channel..." (nan allowed); the predictor is reset
whenever the trial changes. REFERENCE.csv: the expected likelihoods per frame (N x C, from
libtorch). MODE: windowed | streaming. Exits 0 when every likelihood matches within
TOLERANCE (absolute) and prints the largest difference.
"""
import ctypes
import sys

import numpy as np


def main():
    lib_path, model_path, samples_path, reference_path, mode, tol = sys.argv[1:7]
    tol = float(tol)
    lib = ctypes.CDLL(lib_path)
    lib.hp_last_error.restype = ctypes.c_char_p
    lib.hp_model_load.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_void_p)]
    for name in ("hp_model_num_classes", "hp_model_num_channels", "hp_model_sequence_length"):
        getattr(lib, name).argtypes = [ctypes.c_void_p]
    lib.hp_model_class_name.argtypes = [ctypes.c_void_p, ctypes.c_int]
    lib.hp_model_class_name.restype = ctypes.c_char_p
    lib.hp_predictor_create.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p)]
    lib.hp_predictor_reset.argtypes = [ctypes.c_void_p]
    lib.hp_predictor_update.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_float), ctypes.c_int,
                                        ctypes.POINTER(ctypes.c_float), ctypes.c_int]
    lib.hp_predictor_free.argtypes = [ctypes.c_void_p]
    lib.hp_model_free.argtypes = [ctypes.c_void_p]

    model = ctypes.c_void_p()
    status = lib.hp_model_load(model_path.encode(), ctypes.byref(model))
    if status != 0:
        print("load failed:", status, lib.hp_last_error().decode(), file=sys.stderr)
        return 2
    classes = lib.hp_model_num_classes(model)
    channels = lib.hp_model_num_channels(model)
    predictor = ctypes.c_void_p()
    status = lib.hp_predictor_create(model, 1 if mode == "streaming" else 0, ctypes.byref(predictor))
    if status != 0:
        print("create failed:", lib.hp_last_error().decode(), file=sys.stderr)
        return 2
    samples = np.loadtxt(samples_path, delimiter=",", ndmin=2)
    reference = np.loadtxt(reference_path, delimiter=",", ndmin=2)
    if samples.shape[1] != channels + 1 or reference.shape != (samples.shape[0], classes):
        print("unexpected table shapes", samples.shape, reference.shape, file=sys.stderr)
        return 3
    sample = (ctypes.c_float * channels)()
    likelihoods = (ctypes.c_float * classes)()
    worst, bad = 0.0, 0
    trial = None
    for i, row in enumerate(samples):
        if row[0] != trial:
            lib.hp_predictor_reset(predictor)
            trial = row[0]
        for c in range(channels):
            sample[c] = row[1 + c]
        status = lib.hp_predictor_update(predictor, sample, channels, likelihoods, classes)
        if status != 0:
            print("frame", i, "status", status, lib.hp_last_error().decode(), file=sys.stderr)
            bad += 1
            continue
        diff = np.abs(np.array(likelihoods[:]) - reference[i]).max()
        worst = max(worst, float(diff))
        if diff > tol:
            print("frame", i, "differs by", diff, file=sys.stderr)
            bad += 1
    lib.hp_predictor_free(predictor)
    lib.hp_model_free(model)
    print("frames", samples.shape[0], "classes", classes, "max_abs_diff", worst)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
