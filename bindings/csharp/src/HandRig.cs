// Pose vector -> joint rotations of a hand rig in a left-handed engine frame (Unity: x right,
// y up, z forward), with no engine types, so that it is tested outside the engine. The
// conventions (docs/conventions.md, docs/unity.md): each joint's DOFs <joint>_r<a> are
// intrinsic rotations applied in DOF order (ball joints: R = Rz(rz) Ry(ry) Rx(rx)); the root's
// <root>_tx/_ty/_tz are the wrist in the tablet frame T in cm (x right along the top edge, y
// down the screen towards the user, z into the screen).
using System;
using System.Collections.Generic;

namespace Handpose.Runtime
{
    /// <summary>A signed axis of a frame.</summary>
    public enum Axis { PosX, NegX, PosY, NegY, PosZ, NegZ }

    /// <summary>A unit quaternion (x, y, z, w), Unity's component order.</summary>
    public struct Quat
    {
        public double X, Y, Z, W;
        public Quat(double x, double y, double z, double w) { X = x; Y = y; Z = z; W = w; }
        public static readonly Quat Identity = new Quat(0, 0, 0, 1);
        public static Quat operator *(Quat a, Quat b)
        {
            return new Quat(a.W * b.X + a.X * b.W + a.Y * b.Z - a.Z * b.Y, a.W * b.Y - a.X * b.Z + a.Y * b.W + a.Z * b.X,
                            a.W * b.Z + a.X * b.Y - a.Y * b.X + a.Z * b.W, a.W * b.W - a.X * b.X - a.Y * b.Y - a.Z * b.Z);
        }
    }

    /// <summary>A 3-vector (Unity: metres).</summary>
    public struct Vec3
    {
        public double X, Y, Z;
        public Vec3(double x, double y, double z) { X = x; Y = y; Z = z; }
    }

    /// <summary>
    /// Where a handpose joint frame's axes point in the engine bone's local frame: ForX is
    /// the bone axis along handpose's +x (towards the fingertip), ForY along +y (for a right
    /// hand the radial/thumb side), ForZ along +z (the back of the hand). handpose frames are
    /// right-handed and Unity's are left-handed, so a physically consistent map mirrors
    /// (determinant -1); the constructor refuses any other.
    /// </summary>
    public struct AxisMap
    {
        public Axis ForX, ForY, ForZ;
        public AxisMap(Axis forX, Axis forY, Axis forZ) { ForX = forX; ForY = forY; ForZ = forZ; }

        /// <summary>The signed permutation matrix P (row-major; engine = P · handpose).</summary>
        public double[,] Matrix()
        {
            var p = new double[3, 3];
            Axis[] cols = { ForX, ForY, ForZ };
            for (int c = 0; c < 3; ++c) p[Index(cols[c]), c] = Sign(cols[c]);
            return p;
        }

        internal static int Index(Axis a) { return (int)a / 2; }
        internal static double Sign(Axis a) { return (int)a % 2 == 0 ? 1.0 : -1.0; }
    }

    /// <summary>One rig bone driven by the handpose joint <see cref="Joint"/> (e.g. "index_mcp").</summary>
    public struct BoneBinding
    {
        public string Joint;
        public AxisMap Axes;
        public BoneBinding(string joint, AxisMap axes) { Joint = joint; Axes = axes; }
    }

    /// <summary>
    /// Turns a pose vector (named by the model's DOF names) into, per bound bone, the rotation
    /// to apply on top of the bone's bind-pose local rotation
    /// (<c>bone.localRotation = bind * Local[i]</c>) and, for the root joint, the absolute
    /// rotation and position in the tablet anchor's Unity frame (x right, y up = out of the
    /// screen, z away from the user along the screen, metres): the anchor's
    /// <c>rotation * RootRotation</c> and <c>TransformPoint(RootPosition)</c>. Joints with no
    /// DOF in the pose (e.g. grasp templates over a few DOFs) stay at their bind pose.
    /// Apply allocates nothing.
    /// </summary>
    public sealed class HandRig
    {
        private struct Step { public int Dof; public int Axis; public double Sign; }

        private readonly Step[][] steps;  // per bone: rotations in DOF order (engine axis, signed)
        private readonly int rootBone = -1;
        private readonly int[] translation = { -1, -1, -1 };  // DOF of T's x, y, z
        private readonly Quat anchorFromRootBone;  // Q(M Pᵀ): constant part of the root rotation
        private readonly double metresPerUnit;

        /// <summary>Tablet frame T (cm) -> Unity anchor (m): x' = x, y' = -z, z' = -y.</summary>
        public static readonly AxisMap TabletToUnity = new AxisMap(Axis.PosX, Axis.NegZ, Axis.NegY);

        public int NumBones { get { return steps.Length; } }
        /// <summary>Bound joints without any DOF in the pose (a typo, or DOFs the model does not drive).</summary>
        public IReadOnlyList<string> UnmatchedJoints { get; private set; }
        /// <summary>Index of the bone bound to the root joint (the joint with _tx/_ty/_tz DOFs), or -1.</summary>
        public int RootBone { get { return rootBone; } }

        /// <param name="dofNames">the model's DOF names (Model.DofNames).</param>
        /// <param name="bones">the rig's bones; each joint at most once.</param>
        /// <param name="metresPerCm">0.01 for a life-size hand.</param>
        /// <exception cref="ArgumentException">an axis map that is not a mirroring permutation, an unknown
        /// joint, a joint bound twice, or a DOF name this mapping cannot drive (e.g. an oblique hinge's _angle)</exception>
        public HandRig(IReadOnlyList<string> dofNames, IReadOnlyList<BoneBinding> bones, double metresPerCm = 0.01)
        {
            metresPerUnit = metresPerCm;
            var byJoint = new Dictionary<string, int>();
            for (int b = 0; b < bones.Count; ++b)
            {
                string j = bones[b].Joint;
                if (string.IsNullOrEmpty(j)) throw new ArgumentException("bone " + b + ": expected a joint name, got none");
                if (byJoint.ContainsKey(j)) throw new ArgumentException("joint " + j + ": bound to bones " + byJoint[j] + " and " + b);
                CheckMirror(bones[b].Axes, j);
                byJoint[j] = b;
            }
            var lists = new List<Step>[bones.Count];
            for (int b = 0; b < lists.Length; ++b) lists[b] = new List<Step>();
            var seenJoints = new HashSet<string>();
            for (int d = 0; d < dofNames.Count; ++d)
            {
                string name = dofNames[d];
                int cut = name.LastIndexOf('_');
                if (cut <= 0) throw new ArgumentException("DOF " + d + " (" + name + "): expected <joint>_<tx|ty|tz|rx|ry|rz>");
                string joint = name.Substring(0, cut), kind = name.Substring(cut + 1);
                seenJoints.Add(joint);
                int b;
                bool bound = byJoint.TryGetValue(joint, out b);
                if (kind.Length == 2 && kind[0] == 't' && kind[1] >= 'x' && kind[1] <= 'z')
                {
                    translation[kind[1] - 'x'] = d;
                    if (bound) rootBone = b;
                    continue;
                }
                if (kind.Length != 2 || kind[0] != 'r' || kind[1] < 'x' || kind[1] > 'z')
                    throw new ArgumentException("DOF " + d + " (" + name + "): expected a rotation _rx/_ry/_rz or translation " +
                                                "_tx/_ty/_tz (oblique hinges, _angle, are not supported by HandRig)");
                if (!bound) continue;
                Axis target = Pick(bones[b].Axes, kind[1] - 'x');
                // P R_u(θ) Pᵀ = R_{Pu}(det(P) θ) and det P = -1: the angle changes sign.
                lists[b].Add(new Step { Dof = d, Axis = AxisMap.Index(target), Sign = -AxisMap.Sign(target) });
            }
            var unmatched = new List<string>();
            foreach (var j in byJoint.Keys)
                if (!seenJoints.Contains(j)) unmatched.Add(j);
            UnmatchedJoints = unmatched.AsReadOnly();
            steps = new Step[lists.Length][];
            for (int b = 0; b < lists.Length; ++b) steps[b] = lists[b].ToArray();
            anchorFromRootBone = rootBone < 0 ? Quat.Identity : FromMatrix(Multiply(TabletToUnity.Matrix(), Transpose(bones[rootBone].Axes.Matrix())));
        }

        /// <summary>One pose: per bone, the rotation relative to its bind pose (the root bone's entry is its
        /// rotation in the anchor frame instead), and the root position in the anchor frame (m).</summary>
        public void Apply(ReadOnlySpan<double> pose, Span<Quat> local, out Vec3 rootPosition)
        {
            if (local.Length < steps.Length) throw new ArgumentException("HandRig.Apply: " + local.Length + " rotations for " + steps.Length + " bones");
            for (int b = 0; b < steps.Length; ++b)
            {
                Quat q = Quat.Identity;
                foreach (var s in steps[b])
                {
                    if (s.Dof >= pose.Length) throw new ArgumentException("HandRig.Apply: pose has " + pose.Length + " values, DOF " + s.Dof + " needed");
                    double half = 0.5 * s.Sign * pose[s.Dof];
                    double sin = Math.Sin(half);
                    var e = new Quat(s.Axis == 0 ? sin : 0, s.Axis == 1 ? sin : 0, s.Axis == 2 ? sin : 0, Math.Cos(half));
                    q = q * e;
                }
                local[b] = b == rootBone ? anchorFromRootBone * q : q;
            }
            double tx = Value(pose, translation[0]), ty = Value(pose, translation[1]), tz = Value(pose, translation[2]);
            rootPosition = new Vec3(metresPerUnit * tx, -metresPerUnit * tz, -metresPerUnit * ty);
        }

        private static double Value(ReadOnlySpan<double> pose, int dof) { return dof >= 0 && dof < pose.Length ? pose[dof] : 0.0; }

        private static Axis Pick(AxisMap m, int axis) { return axis == 0 ? m.ForX : axis == 1 ? m.ForY : m.ForZ; }

        private static void CheckMirror(AxisMap m, string joint)
        {
            double[,] p = m.Matrix();
            double det = p[0, 0] * (p[1, 1] * p[2, 2] - p[1, 2] * p[2, 1]) - p[0, 1] * (p[1, 0] * p[2, 2] - p[1, 2] * p[2, 0]) +
                         p[0, 2] * (p[1, 0] * p[2, 1] - p[1, 1] * p[2, 0]);
            if (det == 0)
                throw new ArgumentException("joint " + joint + ": axes " + m.ForX + ", " + m.ForY + ", " + m.ForZ + ": expected each bone axis once");
            if (det > 0)
                throw new ArgumentException("joint " + joint + ": axes " + m.ForX + ", " + m.ForY + ", " + m.ForZ +
                                            ": expected a mirroring map (handpose frames are right-handed, Unity's left-handed)");
        }

        internal static double[,] Multiply(double[,] a, double[,] b)
        {
            var c = new double[3, 3];
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j)
                    for (int k = 0; k < 3; ++k) c[i, j] += a[i, k] * b[k, j];
            return c;
        }

        internal static double[,] Transpose(double[,] a)
        {
            var t = new double[3, 3];
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j) t[i, j] = a[j, i];
            return t;
        }

        /// <summary>The quaternion of a proper rotation matrix (Shepperd's method: the largest of w, x, y, z first).</summary>
        public static Quat FromMatrix(double[,] r)
        {
            double t = r[0, 0] + r[1, 1] + r[2, 2];
            if (t > 0)
            {
                double s = 2 * Math.Sqrt(1 + t);
                return new Quat((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s);
            }
            if (r[0, 0] >= r[1, 1] && r[0, 0] >= r[2, 2])
            {
                double s = 2 * Math.Sqrt(1 + r[0, 0] - r[1, 1] - r[2, 2]);
                return new Quat(0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s);
            }
            if (r[1, 1] >= r[2, 2])
            {
                double s = 2 * Math.Sqrt(1 + r[1, 1] - r[0, 0] - r[2, 2]);
                return new Quat((r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s);
            }
            double u = 2 * Math.Sqrt(1 + r[2, 2] - r[0, 0] - r[1, 1]);
            return new Quat((r[0, 2] + r[2, 0]) / u, (r[1, 2] + r[2, 1]) / u, 0.25 * u, (r[1, 0] - r[0, 1]) / u);
        }
    }
}
