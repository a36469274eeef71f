// The value types of handpose_runtime.h with the C layout (sequential, natural alignment:
// hp_contact 24 bytes, hp_frame_info 40 bytes; checked by tests/runtime/csharp_client.cs).
using System;
using System.Runtime.InteropServices;

namespace Handpose.Runtime
{
    /// <summary>hp_status: 0 ok, 1 an empty frame (informational), negative values errors.</summary>
    public enum Status
    {
        Ok = 0,
        NoContacts = 1,
        ErrorArgument = -1,
        ErrorIo = -2,
        ErrorFormat = -3,
        ErrorTruncated = -4,
        ErrorVersion = -5,
        ErrorChecksum = -6,
        ErrorInput = -7,
        ErrorKind = -8,
        ErrorInternal = -9,
    }

    /// <summary>hp_units: the coordinates of touch contacts.</summary>
    public enum Units
    {
        /// <summary>View inches from the screen's top-left corner (the default).</summary>
        Inches = 0,
        /// <summary>Raw device pixels; the model's device geometry converts them.</summary>
        Pixels = 1,
        /// <summary>Raw [0,1]² coordinates, e.g. TUIO.</summary>
        Normalized = 2,
    }

    /// <summary>hp_prediction_mode.</summary>
    public enum PredictionMode
    {
        /// <summary>The trained model: the LSTM over the last L samples (L steps per frame).</summary>
        Windowed = 0,
        /// <summary>LSTM state carried from frame to frame (one step per frame).</summary>
        Streaming = 1,
    }

    /// <summary>HP_KIND_*.</summary>
    public enum ModelKind
    {
        Estimation = 1,
        GraspPrediction = 2,
    }

    /// <summary>hp_contact: one touch point. Id: the device's touch id (-1 if unknown: the
    /// frame is relabelled every time); X, Y in the estimator's <see cref="Units"/>.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct Contact
    {
        public long Id;
        public double X;
        public double Y;

        public Contact(long id, double x, double y)
        {
            Id = id;
            X = x;
            Y = y;
        }
    }

    /// <summary>hp_frame_info: what the estimator did in one frame.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public unsafe struct FrameInfo
    {
        public int NumContacts;
        private int relabelled;
        /// <summary>Finger assignments tested in this frame (0 unless relabelled).</summary>
        public int Candidates;
        public int FramesSinceRelabel;
        /// <summary>Labelling margin 1 - d1/d2 of the last relabel, in [0, 1].</summary>
        public double Confidence;
        /// <summary>d1: squared distance of the chosen pose to the labelling database.</summary>
        public double LabelDistanceSq;
        private fixed sbyte finger[Native.MaxContacts];

        /// <summary>True when the finger labels were recomputed in this frame (a new contact id).</summary>
        public bool Relabelled { get { return relabelled != 0; } }

        /// <summary>Finger of input contact <paramref name="contact"/>: 0 thumb .. 4 little.</summary>
        public int Finger(int contact)
        {
            if (contact < 0 || contact >= Native.MaxContacts)
                throw new ArgumentOutOfRangeException("contact", contact, "expected 0.." + (Native.MaxContacts - 1));
            fixed (sbyte* f = finger) return f[contact];
        }
    }

    /// <summary>Constants and library-wide queries of the C ABI.</summary>
    public static class Native
    {
        /// <summary>HP_MAX_CONTACTS.</summary>
        public const int MaxContacts = 5;

        /// <summary>hp_version(): the native library's version.</summary>
        public static string Version { get { return NativeMethods.Utf8(NativeMethods.hp_version()); } }

        /// <summary>hp_format_version(): the newest runtime-file version the library reads.</summary>
        public static uint FormatVersion { get { return NativeMethods.hp_format_version(); } }

        /// <summary>hp_status_name().</summary>
        public static string StatusName(Status status) { return NativeMethods.Utf8(NativeMethods.hp_status_name(status)); }
    }
}
