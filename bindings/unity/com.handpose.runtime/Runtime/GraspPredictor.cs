// VR hand points + 3-D gaze in, grasp likelihoods and the predicted grasp's hand pose out
// (thesis §7.2, §8). Thin: sample layout, units and the pose -> rig maths are in the plain
// binding (VrInput, HandRig), tested under Mono.
using System;
using UnityEngine;

namespace Handpose.Runtime.Unity
{
    /// <summary>
    /// Each frame, reads the tracked hand points (wrist, palm, the palm normal, five
    /// fingertips) and the gaze point relative to <see cref="head"/>, streams them through the
    /// grasp network, and exposes <see cref="Likelihoods"/> (class 0 = idle) and
    /// <see cref="MostLikely"/>. With a model exported with --grasp-templates it also exposes
    /// the most likely grasp's stored template (<see cref="MostLikelyTemplate"/>, the
    /// pre-animated hand pose the thesis's VR app chooses, §8) and the templates blended by the
    /// likelihoods (<see cref="GraspPose"/>, which moves smoothly between grasps); with a
    /// <see cref="mapping"/>, one of them (<see cref="poseMostLikelyTemplate"/>) is applied to the rig.
    /// </summary>
    public sealed class GraspPredictor : MonoBehaviour
    {
        [Tooltip("A grasp-prediction runtime file (handpose-export of a vr-hand / vr-gaze / vr-combined model), renamed to .bytes")]
        public TextAsset model;
        public PredictionMode mode = PredictionMode.Streaming;
        [Tooltip("The headset: positions are taken in its local frame")]
        public Transform head;
        public Transform wrist, palm;
        [Tooltip("The palm normal (out of the palm) in the palm transform's local axes")]
        public Vector3 palmNormalLocal = Vector3.down;
        [Tooltip("Thumb, index, middle, ring, little")]
        public Transform[] fingertips = new Transform[5];
        [Tooltip("The 3-D gaze point (e.g. the eye tracker's hit point)")]
        public Transform gaze;
        [Tooltip("Palm normal offset used at training (handpose-analyze prepare-vr default: 1 mm)")]
        public float normalOffsetMm = 1f;
        [Header("Optional: pose the predicted grasp")]
        public HandRigMapping mapping;
        public Transform rigRoot;
        [Tooltip("Pose the rig with the most likely grasp's template (snaps between grasps) instead of the blended pose")]
        public bool poseMostLikelyTemplate;

        public float[] Likelihoods { get; private set; }
        public int MostLikely { get; private set; }
        public string MostLikelyName { get { return loaded.ClassNames[MostLikely]; } }
        /// <summary>The grasp pose (template DOFs of the model), or null without templates.</summary>
        public double[] GraspPose { get; private set; }
        /// <summary>The stored template of the most likely grasp (same DOFs as <see cref="GraspPose"/>), or null without templates.</summary>
        public double[] MostLikelyTemplate { get; private set; }

        private Model loaded;
        private Predictor predictor;
        private VrLayout layout;
        private float[] sample;
        private readonly Vec3[] tips = new Vec3[5];
        private HandRig rig;
        private Transform[] bones;
        private Quaternion[] bind;
        private Quat[] rotations;

        private void Awake()
        {
            loaded = Model.Load(model.bytes);
            predictor = loaded.CreatePredictor(mode);
            layout = VrLayout.FromChannels(loaded.ChannelNames);
            sample = new float[loaded.NumChannels];
            Likelihoods = new float[loaded.NumClasses];
            if (loaded.NumDofs > 0)
            {
                GraspPose = new double[loaded.NumDofs];
                MostLikelyTemplate = new double[loaded.NumDofs];
            }
            if (mapping != null && GraspPose != null)
            {
                rig = mapping.CreateRig(loaded.DofNames);
                bones = mapping.Resolve(rigRoot);
                bind = new Quaternion[bones.Length];
                for (int b = 0; b < bones.Length; ++b) bind[b] = bones[b].localRotation;
                rotations = new Quat[bones.Length];
            }
        }

        /// <summary>A new trial (e.g. the hand left the workspace): empty window, zero state.</summary>
        public void ResetTrial() { predictor.Reset(); }

        private Vec3 Local(Transform t) { return t == null ? default(Vec3) : UnityConversions.FromUnity(head.InverseTransformPoint(t.position)); }

        private void Update()
        {
            for (int i = 0; i < 5; ++i) tips[i] = Local(fingertips[i]);
            Vec3 normal = palm == null ? default(Vec3) : UnityConversions.FromUnity(head.InverseTransformDirection(palm.TransformDirection(palmNormalLocal).normalized));
            VrInput.Fill(layout, sample, Local(wrist), Local(palm), normal, tips, Local(gaze), normalOffsetMm);
            try
            {
                predictor.Update(sample, Likelihoods);
            }
            catch (HandposeInputException e)
            {
                Debug.LogWarning(name + ": sample refused: " + e.Message);
                return;
            }
            MostLikely = Predictor.MostLikely(Likelihoods);
            if (GraspPose == null) return;
            predictor.GraspPose(GraspPose);
            loaded.GraspTemplate(MostLikely, MostLikelyTemplate);
            if (rig == null) return;
            Vec3 root;
            rig.Apply(poseMostLikelyTemplate ? MostLikelyTemplate : GraspPose, rotations, out root);
            UnityConversions.Apply(rig, bones, bind, rotations, root, rigRoot);
        }

        private void OnDestroy()
        {
            if (predictor != null) predictor.Dispose();
            if (loaded != null) loaded.Dispose();
        }
    }
}
