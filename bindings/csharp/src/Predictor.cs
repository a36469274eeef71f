// Streaming grasp prediction from gaze or VR hand + gaze samples (thesis §6.5.2, §7.2, §8).
using System;

namespace Handpose.Runtime
{
    /// <summary>
    /// Streams one raw sample per frame (the model's <see cref="Model.ChannelNames"/>: gaze
    /// relative to the object box in px + validity flag, or the VR hand vector (24 values)
    /// and the 3-D gaze point, mm) through a grasp-prediction network and gives the class
    /// likelihoods (softmax; class 0 = idle) and, for models exported with grasp templates,
    /// the hand pose blended from the templates by those likelihoods.
    /// </summary>
    /// <remarks>
    /// Thread rules (those of the C ABI): calls on one predictor are serialised by a lock in
    /// the native library; use one predictor per stream. Dispose may be called from any
    /// thread: a call in progress finishes first, later calls throw
    /// <see cref="ObjectDisposedException"/>. Update and GraspPose allocate nothing.
    /// </remarks>
    public sealed class Predictor : IDisposable
    {
        private readonly PredictorHandle handle;

        public PredictionMode Mode { get; private set; }
        public int NumClasses { get; private set; }
        public int NumChannels { get; private set; }
        /// <summary>DOFs of the grasp pose (0: the model has no templates).</summary>
        public int NumDofs { get; private set; }

        /// <exception cref="HandposeModelKindException">the model is an estimation model</exception>
        /// <exception cref="HandposeArgumentException">an undefined mode</exception>
        public Predictor(Model model, PredictionMode mode)
        {
            if (model == null) throw new ArgumentNullException("model");
            model.ThrowIfDisposed();
            PredictorHandle h;
            Status status = NativeMethods.hp_predictor_create(model.Handle, (int)mode, out h);
            if ((int)status < 0)
            {
                string message = NativeMethods.Utf8(NativeMethods.hp_last_error());
                h.Dispose();
                throw HandposeException.FromStatus(status, message);
            }
            handle = h;
            Mode = mode;
            NumClasses = model.NumClasses;
            NumChannels = model.NumChannels;
            NumDofs = model.NumDofs;
        }

        /// <summary>A new trial: empty window, zero LSTM state.</summary>
        public void Reset()
        {
            ThrowIfDisposed();
            HandposeException.Check(NativeMethods.hp_predictor_reset(handle));
        }

        /// <summary>One frame (hp_predictor_update).</summary>
        /// <param name="sample"><see cref="NumChannels"/> raw values; a gaze frame without a sample has validity 0 (its x, y are ignored).</param>
        /// <param name="likelihoods">receives <see cref="NumClasses"/> values.</param>
        /// <exception cref="HandposeInputException">wrong channel count, NaN in a used channel, validity not 0/1 (state unchanged)</exception>
        /// <exception cref="HandposeArgumentException">missing or too short buffers</exception>
        public unsafe void Update(ReadOnlySpan<float> sample, Span<float> likelihoods)
        {
            ThrowIfDisposed();
            Status status;
            fixed (float* s = sample)
            fixed (float* l = likelihoods)
                status = NativeMethods.hp_predictor_update(handle, s, sample.Length, l, likelihoods.Length);
            HandposeException.Check(status);
        }

        /// <summary>The grasp templates blended by the last likelihoods (hp_predictor_grasp_pose).</summary>
        /// <exception cref="HandposeArgumentException">no templates in the model, no frame since the reset, or a short buffer</exception>
        public unsafe void GraspPose(Span<double> pose)
        {
            ThrowIfDisposed();
            Status status;
            fixed (double* p = pose) status = NativeMethods.hp_predictor_grasp_pose(handle, p, pose.Length);
            HandposeException.Check(status);
        }

        /// <summary>Index of the largest likelihood (ties: the lower index).</summary>
        public static int MostLikely(ReadOnlySpan<float> likelihoods)
        {
            int best = 0;
            for (int c = 1; c < likelihoods.Length; ++c)
                if (likelihoods[c] > likelihoods[best]) best = c;
            return best;
        }

        private void ThrowIfDisposed()
        {
            if (handle.IsClosed) throw new ObjectDisposedException("Handpose.Runtime.Predictor");
        }

        public void Dispose() { handle.Dispose(); }
    }
}
