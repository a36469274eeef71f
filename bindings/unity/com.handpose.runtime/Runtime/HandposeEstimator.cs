// Touch points in, a posed hand rig out, once per frame. Thin on purpose: loading, streaming
// and the pose -> rig maths live in the plain binding (Handpose.Runtime), tested under Mono.
using System;
using UnityEngine;

namespace Handpose.Runtime.Unity
{
    /// <summary>
    /// Feed each frame's touch contacts with <see cref="SetContact"/> (device touch id +
    /// position in <see cref="units"/>); in LateUpdate the estimator runs once and writes the
    /// 48 DOF onto the rig's bones through <see cref="mapping"/>. The wrist is placed in
    /// <see cref="tabletAnchor"/>'s frame: its origin is the screen's top-left corner as the
    /// user sees it, +x along the top edge, +y out of the screen, +z along the left edge away
    /// from the user (the handpose tablet frame, mirrored into Unity's left-handed axes).
    /// </summary>
    public sealed class HandposeEstimator : MonoBehaviour
    {
        [Tooltip("The runtime file from handpose-export --format runtime, renamed to .bytes")]
        public TextAsset model;
        public HandRigMapping mapping;
        [Tooltip("Parent of the bone paths in the mapping")]
        public Transform rigRoot;
        [Tooltip("The tablet's top-left screen corner (see the class summary for its axes)")]
        public Transform tabletAnchor;
        public Units units = Units.Inches;

        /// <summary>The last pose (Model.DofNames order: cm and rad) and what the labelling did.</summary>
        public double[] Pose { get; private set; }
        public FrameInfo LastFrame { get { return info; } }
        public Model LoadedModel { get; private set; }

        private Estimator estimator;
        private HandRig rig;
        private Transform[] bones;
        private Quaternion[] bind;
        private Quat[] rotations;
        private readonly Contact[] contacts = new Contact[Native.MaxContacts];
        private int count;
        private FrameInfo info;

        private void Awake()
        {
            LoadedModel = Model.Load(model.bytes);
            estimator = LoadedModel.CreateEstimator();
            estimator.SetUnits(units);
            Pose = new double[LoadedModel.NumDofs];
            rig = mapping.CreateRig(LoadedModel.DofNames);
            foreach (var j in rig.UnmatchedJoints) Debug.LogWarning(name + ": joint " + j + " has no DOF in " + model.name);
            bones = mapping.Resolve(rigRoot);
            bind = new Quaternion[bones.Length];
            for (int b = 0; b < bones.Length; ++b) bind[b] = bones[b].localRotation;
            rotations = new Quat[bones.Length];
        }

        /// <summary>Adds one contact to this frame (at most 5; more are refused by the runtime's rule, here silently dropped).</summary>
        public void SetContact(long touchId, double x, double y)
        {
            if (count < contacts.Length) contacts[count++] = new Contact(touchId, x, y);
        }

        /// <summary>Forget the finger labels (e.g. a new user).</summary>
        public void ResetLabels() { estimator.Reset(); }

        private void LateUpdate()
        {
            var frame = new ReadOnlySpan<Contact>(contacts, 0, count);
            count = 0;
            try
            {
                if (estimator.Update(frame, Pose, out info) != Status.Ok) return;  // no contact: keep the last pose
            }
            catch (HandposeInputException e)
            {
                Debug.LogWarning(name + ": frame refused: " + e.Message);
                return;
            }
            Vec3 root;
            rig.Apply(Pose, rotations, out root);
            UnityConversions.Apply(rig, bones, bind, rotations, root, tabletAnchor);
        }

        private void OnDestroy()
        {
            if (estimator != null) estimator.Dispose();
            if (LoadedModel != null) LoadedModel.Dispose();
        }
    }
}
