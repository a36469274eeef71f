// Streaming hand-pose estimation from touch frames (thesis §4.2.2).
using System;

namespace Handpose.Runtime
{
    /// <summary>
    /// Streams touch frames through an estimation model: each frame's contacts (with the
    /// device's touch ids) give the 48-DOF hand pose (root translation = wrist in the tablet
    /// frame T in cm, angles in rad; docs/conventions.md). Finger labels are recomputed only
    /// when a contact id appears that the previous frame did not have.
    /// </summary>
    /// <remarks>
    /// Thread rules (those of the C ABI): calls on one estimator are serialised by a lock in
    /// the native library, so concurrent calls are safe but wait for each other; use one
    /// estimator per touch stream. Dispose may be called from any thread at any time: a call
    /// in progress finishes first, later calls throw <see cref="ObjectDisposedException"/>.
    /// <see cref="Update(ReadOnlySpan{Contact}, Span{double}, out FrameInfo)"/> allocates
    /// nothing, native or managed.
    /// </remarks>
    public sealed class Estimator : IDisposable
    {
        private readonly EstimatorHandle handle;

        /// <summary>Values written per frame (the model's DOF count).</summary>
        public int NumDofs { get; private set; }

        /// <exception cref="HandposeModelKindException">the model is a grasp-prediction model</exception>
        public Estimator(Model model)
        {
            if (model == null) throw new ArgumentNullException("model");
            model.ThrowIfDisposed();
            EstimatorHandle h;
            Status status = NativeMethods.hp_estimator_create(model.Handle, out h);
            if ((int)status < 0)
            {
                string message = NativeMethods.Utf8(NativeMethods.hp_last_error());
                h.Dispose();
                throw HandposeException.FromStatus(status, message);
            }
            handle = h;
            NumDofs = model.NumDofs;
        }

        /// <summary>The coordinates of the contacts passed to Update (default inches).</summary>
        /// <exception cref="HandposeArgumentException">pixels for a model without a device pixel size, or an undefined value</exception>
        public void SetUnits(Units units)
        {
            ThrowIfDisposed();
            HandposeException.Check(NativeMethods.hp_estimator_set_units(handle, (int)units));
        }

        /// <summary>Forgets the labels: the next frame is relabelled.</summary>
        public void Reset()
        {
            ThrowIfDisposed();
            HandposeException.Check(NativeMethods.hp_estimator_reset(handle));
        }

        /// <summary>One touch frame (hp_estimator_update).</summary>
        /// <param name="contacts">0 to 5 contacts.</param>
        /// <param name="pose">receives <see cref="NumDofs"/> values.</param>
        /// <param name="info">what the labelling did.</param>
        /// <returns><see cref="Status.Ok"/>, or <see cref="Status.NoContacts"/> for an empty frame (pose untouched).</returns>
        /// <exception cref="HandposeInputException">NaN/inf position, more than 5 contacts, duplicate ids (state unchanged)</exception>
        /// <exception cref="HandposeArgumentException">pose buffer empty or shorter than <see cref="NumDofs"/></exception>
        public unsafe Status Update(ReadOnlySpan<Contact> contacts, Span<double> pose, out FrameInfo info)
        {
            ThrowIfDisposed();
            FrameInfo fi;
            Status status;
            fixed (Contact* c = contacts)
            fixed (double* p = pose)
                status = NativeMethods.hp_estimator_update(handle, c, contacts.Length, p, pose.Length, &fi);
            info = fi;
            return HandposeException.Check(status);
        }

        /// <summary>One touch frame without the frame info.</summary>
        public unsafe Status Update(ReadOnlySpan<Contact> contacts, Span<double> pose)
        {
            ThrowIfDisposed();
            Status status;
            fixed (Contact* c = contacts)
            fixed (double* p = pose)
                status = NativeMethods.hp_estimator_update(handle, c, contacts.Length, p, pose.Length, null);
            return HandposeException.Check(status);
        }

        /// <summary>One touch frame from the first <paramref name="count"/> entries of a reused
        /// array (null arrays reach the runtime, which names the missing buffer).</summary>
        public unsafe Status Update(Contact[] contacts, int count, double[] pose, out FrameInfo info)
        {
            ThrowIfDisposed();
            if (contacts != null && (count < 0 || count > contacts.Length))
                throw new HandposeArgumentException("Estimator.Update: count " + count + " outside the contact array's 0.." +
                                                    contacts.Length);
            FrameInfo fi;
            Status status;
            fixed (Contact* c = contacts)
            fixed (double* p = pose)
                status = NativeMethods.hp_estimator_update(handle, c, count, p, pose == null ? 0 : pose.Length, &fi);
            info = fi;
            return HandposeException.Check(status);
        }

        private void ThrowIfDisposed()
        {
            if (handle.IsClosed) throw new ObjectDisposedException("Handpose.Runtime.Estimator");
        }

        public void Dispose() { handle.Dispose(); }
    }
}
