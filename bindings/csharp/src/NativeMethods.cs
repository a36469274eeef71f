// P/Invoke declarations of handpose_runtime.h, one per hp_* function, written by hand
// against the header (tests/runtime/csharp_client.cs checks that none is missing and that
// the parameter counts agree). Pointers instead of marshalled arrays keep the per-frame path
// free of managed allocation; SafeHandle parameters make the marshaller hold a reference
// for the duration of the call, so a concurrent Dispose cannot free a handle in use.
using System;
using System.Runtime.InteropServices;

namespace Handpose.Runtime
{
    internal static unsafe class NativeMethods
    {
        // Resolved as libhandpose_runtime.so (Linux), handpose_runtime.dll, libhandpose_runtime.dylib.
        internal const string Library = "handpose_runtime";

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern IntPtr hp_version();
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern uint hp_format_version();
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern IntPtr hp_status_name(Status status);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern IntPtr hp_last_error();

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern Status hp_model_load(byte* path, out ModelHandle model);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern Status hp_model_load_memory(byte* data, UIntPtr size, out ModelHandle model);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern void hp_model_free(IntPtr model);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int hp_model_kind(ModelHandle model);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int hp_model_num_dofs(ModelHandle model);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern IntPtr hp_model_dof_name(ModelHandle model, int dof);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int hp_model_num_classes(ModelHandle model);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern IntPtr hp_model_class_name(ModelHandle model, int index);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int hp_model_num_channels(ModelHandle model);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern IntPtr hp_model_channel_name(ModelHandle model, int index);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int hp_model_sequence_length(ModelHandle model);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern Status hp_model_grasp_template(ModelHandle model, int classIndex, double* pose, int poseCapacity);

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern Status hp_estimator_create(ModelHandle model, out EstimatorHandle estimator);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern void hp_estimator_free(IntPtr estimator);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern Status hp_estimator_set_units(EstimatorHandle estimator, int units);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern Status hp_estimator_reset(EstimatorHandle estimator);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern Status hp_estimator_update(EstimatorHandle estimator, Contact* contacts, int numContacts,
                                                          double* pose, int poseCapacity, FrameInfo* info);

        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern Status hp_predictor_create(ModelHandle model, int mode, out PredictorHandle predictor);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern void hp_predictor_free(IntPtr predictor);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern Status hp_predictor_reset(PredictorHandle predictor);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern Status hp_predictor_update(PredictorHandle predictor, float* sample, int numChannels,
                                                          float* likelihoods, int likelihoodsCapacity);
        [DllImport(Library, CallingConvention = CallingConvention.Cdecl)]
        internal static extern Status hp_predictor_grasp_pose(PredictorHandle predictor, double* pose, int poseCapacity);

        // A NUL-terminated UTF-8 string owned by the library (static or model-lifetime), or null.
        internal static string Utf8(IntPtr p)
        {
            if (p == IntPtr.Zero) return null;
            byte* b = (byte*)p;
            int n = 0;
            while (b[n] != 0) ++n;
            return System.Text.Encoding.UTF8.GetString(b, n);
        }
    }

    /// <summary>Owns an hp_model*. Released by hp_model_free once no call uses it.</summary>
    internal sealed class ModelHandle : SafeHandle
    {
        internal ModelHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }
        protected override bool ReleaseHandle() { NativeMethods.hp_model_free(handle); return true; }
    }

    /// <summary>Owns an hp_estimator*.</summary>
    internal sealed class EstimatorHandle : SafeHandle
    {
        internal EstimatorHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }
        protected override bool ReleaseHandle() { NativeMethods.hp_estimator_free(handle); return true; }
    }

    /// <summary>Owns an hp_predictor*.</summary>
    internal sealed class PredictorHandle : SafeHandle
    {
        internal PredictorHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }
        protected override bool ReleaseHandle() { NativeMethods.hp_predictor_free(handle); return true; }
    }
}
