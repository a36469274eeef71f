// One VR frame -> the raw input sample of a VR grasp network (thesis §7.2; docs/runtime-format.md):
// channels hand_<point>_<axis>_mm (24: wrist, palm, palm + offset · unit normal, fingertips thumb..
// little) and/or gaze_<axis>_mm (3), in the head-mounted Leap frame (origin at the headset, x right,
// y up, z towards the user, mm; docs/grasp-recordings.md). Engine positions are head-local in
// Unity's frame (x right, y up, z forward, m): z changes sign and metres become millimetres.
using System;
using System.Collections.Generic;

namespace Handpose.Runtime
{
    /// <summary>Which VR inputs a grasp model takes, read once from its channel names.</summary>
    public struct VrLayout
    {
        public bool Hand, Gaze;
        public int NumChannels;

        /// <exception cref="ArgumentException">channel names of a gaze-video (non-VR) model, or in another order</exception>
        public static VrLayout FromChannels(IReadOnlyList<string> channels)
        {
            var l = new VrLayout { NumChannels = channels.Count };
            l.Hand = channels.Count >= 24 && channels[0].StartsWith("hand_", StringComparison.Ordinal);
            int gazeAt = l.Hand ? 24 : 0;
            l.Gaze = channels.Count == gazeAt + 3 && channels[gazeAt].StartsWith("gaze_", StringComparison.Ordinal) &&
                     channels[gazeAt].EndsWith("_mm", StringComparison.Ordinal);
            if (channels.Count != (l.Hand ? 24 : 0) + (l.Gaze ? 3 : 0) || channels.Count == 0)
                throw new ArgumentException("expected the channels of a VR model (hand_*_mm x 24 and/or gaze_*_mm x 3), got " +
                                            channels.Count + " starting with " + (channels.Count > 0 ? channels[0] : "none"));
            return l;
        }
    }

    public static class VrInput
    {
        /// <summary>A head-local Unity point (m) in the head-mounted Leap frame (mm).</summary>
        public static Vec3 HeadToLeapMm(Vec3 p) { return new Vec3(1000 * p.X, 1000 * p.Y, -1000 * p.Z); }

        /// <summary>Writes one frame's sample (allocates nothing). Points are head-local Unity
        /// positions in metres; palmNormal is a unit direction; tips thumb..little (5).</summary>
        /// <param name="normalOffsetMm">the length of the palm-normal offset the model was trained with (1 mm in handpose-analyze's default)</param>
        public static void Fill(VrLayout layout, Span<float> sample, Vec3 wrist, Vec3 palm, Vec3 palmNormal,
                                ReadOnlySpan<Vec3> tips, Vec3 gaze, double normalOffsetMm = 1.0)
        {
            if (sample.Length != layout.NumChannels)
                throw new ArgumentException("VrInput.Fill: sample holds " + sample.Length + " values, the model takes " + layout.NumChannels);
            int k = 0;
            if (layout.Hand)
            {
                if (tips.Length != 5) throw new ArgumentException("VrInput.Fill: expected 5 fingertips, got " + tips.Length);
                Put(sample, ref k, HeadToLeapMm(wrist));
                Vec3 p = HeadToLeapMm(palm);
                Put(sample, ref k, p);
                Put(sample, ref k, new Vec3(p.X + normalOffsetMm * palmNormal.X, p.Y + normalOffsetMm * palmNormal.Y,
                                            p.Z - normalOffsetMm * palmNormal.Z));
                for (int t = 0; t < 5; ++t) Put(sample, ref k, HeadToLeapMm(tips[t]));
            }
            if (layout.Gaze) Put(sample, ref k, HeadToLeapMm(gaze));
        }

        private static void Put(Span<float> s, ref int k, Vec3 v)
        {
            s[k++] = (float)v.X;
            s[k++] = (float)v.Y;
            s[k++] = (float)v.Z;
        }
    }
}
