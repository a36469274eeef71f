// The DOF-name -> bone mapping asset: which rig bone each handpose joint drives and how the
// joint frame's axes lie in that bone (docs/unity.md). All the maths is in the plain binding
// (Handpose.Runtime.HandRig, tested outside Unity); this asset only stores the choices.
using System;
using System.Collections.Generic;
using UnityEngine;

namespace Handpose.Runtime.Unity
{
    [CreateAssetMenu(menuName = "handpose/Hand Rig Mapping", fileName = "HandRigMapping")]
    public sealed class HandRigMapping : ScriptableObject
    {
        [Serializable]
        public struct Bone
        {
            [Tooltip("handpose joint, e.g. root, thumb_cmc, index_mcp (the DOF names without _rz/_ry/_rx)")]
            public string joint;
            [Tooltip("Transform path below the rig root, e.g. Wrist/Index1")]
            public string bonePath;
            [Tooltip("Bone axis along handpose +x (towards the fingertip)")]
            public Axis forX;
            [Tooltip("Bone axis along handpose +y (radial / thumb side of a right hand)")]
            public Axis forY;
            [Tooltip("Bone axis along handpose +z (back of the hand); the three must mirror (determinant -1)")]
            public Axis forZ;
        }

        [Tooltip("Metres per handpose centimetre (0.01: life size)")]
        public float metresPerCm = 0.01f;
        public List<Bone> bones = new List<Bone>();

        /// <summary>The rig for a model's DOF names (throws ArgumentException for a bad axis map).</summary>
        public HandRig CreateRig(IReadOnlyList<string> dofNames)
        {
            var bindings = new BoneBinding[bones.Count];
            for (int i = 0; i < bones.Count; ++i)
                bindings[i] = new BoneBinding(bones[i].joint, new AxisMap(bones[i].forX, bones[i].forY, bones[i].forZ));
            return new HandRig(dofNames, bindings, metresPerCm);
        }

        /// <summary>Resolves the bones below rigRoot; a missing path is an error naming it.</summary>
        public Transform[] Resolve(Transform rigRoot)
        {
            var t = new Transform[bones.Count];
            for (int i = 0; i < bones.Count; ++i)
            {
                t[i] = rigRoot.Find(bones[i].bonePath);
                if (t[i] == null)
                    throw new ArgumentException(name + ": bone " + bones[i].bonePath + " (joint " + bones[i].joint + ") not found below " + rigRoot.name);
            }
            return t;
        }

        // The 15 moving joints of configs/hand/default-48dof.toml (little_dip is fixed), for a rig whose bones are named after
        // them and whose bone frames are handpose's with z mirrored (x along the bone, y radial,
        // z palmar): edit the paths and axes for your rig.
        [ContextMenu("Fill with the default-48dof joints")]
        private void FillDefault()
        {
            bones.Clear();
            string[] joints = { "root", "thumb_cmc", "thumb_mcp", "thumb_ip", "index_mcp", "index_pip", "index_dip", "middle_mcp",
                                "middle_pip", "middle_dip", "ring_mcp", "ring_pip", "ring_dip", "little_mcp", "little_pip" };
            foreach (var j in joints)
                bones.Add(new Bone { joint = j, bonePath = j, forX = Axis.PosX, forY = Axis.PosY, forZ = Axis.NegZ });
        }
    }

    internal static class UnityConversions
    {
        internal static Quaternion ToUnity(Quat q) { return new Quaternion((float)q.X, (float)q.Y, (float)q.Z, (float)q.W); }
        internal static Vector3 ToUnity(Vec3 v) { return new Vector3((float)v.X, (float)v.Y, (float)v.Z); }
        internal static Vec3 FromUnity(Vector3 v) { return new Vec3(v.x, v.y, v.z); }

        // Applies a rig pose: bind-relative local rotations, the root absolutely in the anchor's frame.
        internal static void Apply(HandRig rig, Transform[] bones, Quaternion[] bind, Quat[] rotations, Vec3 root, Transform anchor)
        {
            for (int b = 0; b < bones.Length; ++b)
            {
                if (b == rig.RootBone)
                {
                    bones[b].SetPositionAndRotation(anchor.TransformPoint(ToUnity(root)), anchor.rotation * ToUnity(rotations[b]));
                }
                else
                {
                    bones[b].localRotation = bind[b] * ToUnity(rotations[b]);
                }
            }
        }
    }
}
