// A loaded runtime file (docs/runtime-format.md).
using System;
using System.Collections.Generic;
using System.Collections.ObjectModel;
using System.Text;

namespace Handpose.Runtime
{
    /// <summary>
    /// A model loaded from a runtime file written by <c>handpose-export --format runtime</c>:
    /// an estimation model (touches -> 48 DOF hand pose) or a grasp-prediction network.
    /// </summary>
    /// <remarks>
    /// Thread rules (those of the C ABI): a model is immutable, so any number of threads may
    /// read it and create estimators or predictors from it at the same time. The native model
    /// is reference counted: disposing the Model while estimators or predictors made from it
    /// are alive is safe (they keep their share). Dispose may be called from any thread, also
    /// while another thread is inside a call on this model: the handle is freed when that call
    /// returns. Names are read once at load, so the properties allocate nothing.
    /// </remarks>
    public sealed class Model : IDisposable
    {
        internal readonly ModelHandle Handle;
        private readonly ReadOnlyCollection<string> dofNames, classNames, channelNames;

        /// <summary>Estimation or grasp prediction.</summary>
        public ModelKind Kind { get; private set; }
        /// <summary>Estimation: the pose DOFs; grasp prediction: the DOFs of the grasp pose templates (0: none).</summary>
        public int NumDofs { get { return dofNames.Count; } }
        /// <summary>Pose vector layout (docs/conventions.md): root_tx..root_rx, then each joint's DOFs.</summary>
        public IReadOnlyList<string> DofNames { get { return dofNames; } }
        /// <summary>Grasp prediction: class names, 0 = idle (empty for estimation models).</summary>
        public IReadOnlyList<string> ClassNames { get { return classNames; } }
        /// <summary>Grasp prediction: the raw per-frame input channels in order (empty for estimation models).</summary>
        public IReadOnlyList<string> ChannelNames { get { return channelNames; } }
        /// <summary>Grasp prediction: window length L of the trained model (-1 for estimation models).</summary>
        public int SequenceLength { get; private set; }
        public int NumClasses { get { return classNames.Count; } }
        public int NumChannels { get { return channelNames.Count; } }

        private Model(ModelHandle handle)
        {
            Handle = handle;
            Kind = (ModelKind)NativeMethods.hp_model_kind(handle);
            dofNames = Names(NativeMethods.hp_model_num_dofs(handle), i => NativeMethods.hp_model_dof_name(handle, i));
            classNames = Names(NativeMethods.hp_model_num_classes(handle), i => NativeMethods.hp_model_class_name(handle, i));
            channelNames = Names(NativeMethods.hp_model_num_channels(handle), i => NativeMethods.hp_model_channel_name(handle, i));
            SequenceLength = NativeMethods.hp_model_sequence_length(handle);
        }

        private static ReadOnlyCollection<string> Names(int count, Func<int, IntPtr> name)
        {
            var names = new string[Math.Max(0, count)];
            for (int i = 0; i < names.Length; ++i) names[i] = NativeMethods.Utf8(name(i));
            return Array.AsReadOnly(names);
        }

        /// <summary>Loads a runtime file (hp_model_load).</summary>
        /// <exception cref="HandposeModelFileException">missing, malformed, truncated, newer or corrupted file</exception>
        /// <exception cref="HandposeArgumentException">path is null</exception>
        public static unsafe Model Load(string path)
        {
            ModelHandle handle;
            Status status;
            if (path == null)
            {
                status = NativeMethods.hp_model_load(null, out handle);
            }
            else
            {
                byte[] utf8 = new byte[Encoding.UTF8.GetByteCount(path) + 1];
                Encoding.UTF8.GetBytes(path, 0, path.Length, utf8, 0);
                fixed (byte* p = utf8) status = NativeMethods.hp_model_load(p, out handle);
            }
            return FromLoad(status, handle);
        }

        /// <summary>Parses a runtime file held in memory (hp_model_load_memory), e.g. a Unity TextAsset's bytes.</summary>
        public static unsafe Model Load(byte[] data)
        {
            ModelHandle handle;
            Status status;
            // fixed gives null for an empty array; the runtime then reports a truncated file, not a null argument.
            byte[] pinned = data != null && data.Length == 0 ? OneByte : data;
            fixed (byte* p = pinned) status = NativeMethods.hp_model_load_memory(p, (UIntPtr)(data == null ? 0 : data.Length), out handle);
            return FromLoad(status, handle);
        }

        private static readonly byte[] OneByte = new byte[1];

        private static Model FromLoad(Status status, ModelHandle handle)
        {
            if ((int)status < 0)
            {
                string message = NativeMethods.Utf8(NativeMethods.hp_last_error());
                handle.Dispose();
                throw HandposeException.FromStatus(status, message);
            }
            return new Model(handle);
        }

        /// <summary>
        /// The stored grasp pose template of one class (hp_model_grasp_template): the
        /// pre-animated hand pose of that grasp (thesis §8), <see cref="NumDofs"/> values in the
        /// order of <see cref="DofNames"/>. Allocates nothing.
        /// </summary>
        /// <exception cref="HandposeArgumentException">an estimation model, a model without templates,
        /// a class index outside 0..NumClasses-1, or a buffer shorter than NumDofs (pose untouched)</exception>
        /// <exception cref="ObjectDisposedException">the model was disposed</exception>
        public unsafe void GraspTemplate(int classIndex, Span<double> pose)
        {
            ThrowIfDisposed();
            Status status;
            fixed (double* p = pose) status = NativeMethods.hp_model_grasp_template(Handle, classIndex, p, pose.Length);
            HandposeException.Check(status);
        }

        /// <summary>The grasp pose template of one class in a new array (allocates; see the Span overload).</summary>
        public double[] GraspTemplate(int classIndex)
        {
            var pose = new double[NumDofs];
            GraspTemplate(classIndex, pose);
            return pose;
        }

        /// <summary>A streaming estimator over this model (estimation models only).</summary>
        public Estimator CreateEstimator() { return new Estimator(this); }

        /// <summary>A streaming grasp predictor over this model (grasp-prediction models only).</summary>
        public Predictor CreatePredictor(PredictionMode mode) { return new Predictor(this, mode); }

        internal void ThrowIfDisposed()
        {
            if (Handle.IsClosed) throw new ObjectDisposedException("Handpose.Runtime.Model");
        }

        public void Dispose() { Handle.Dispose(); }
    }
}
