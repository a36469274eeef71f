// Failing hp_* calls become exceptions that carry the status and hp_last_error()'s message
// (read on the calling thread right after the call: the message is thread-local in C).
using System;

namespace Handpose.Runtime
{
    /// <summary>A failed runtime call: <see cref="Status"/> and the runtime's own message.</summary>
    public class HandposeException : Exception
    {
        public Status Status { get; private set; }

        public HandposeException(Status status, string message) : base(message) { Status = status; }

        // The runtime's status and message become the matching exception type.
        internal static HandposeException FromStatus(Status status, string message)
        {
            switch (status)
            {
                case Status.ErrorArgument: return new HandposeArgumentException(message);
                case Status.ErrorInput: return new HandposeInputException(message);
                case Status.ErrorKind: return new HandposeModelKindException(message);
                case Status.ErrorIo:
                case Status.ErrorFormat:
                case Status.ErrorTruncated:
                case Status.ErrorVersion:
                case Status.ErrorChecksum: return new HandposeModelFileException(status, message);
                default: return new HandposeException(status, message);
            }
        }

        // Throws unless status is Ok or NoContacts; returns status otherwise.
        internal static Status Check(Status status)
        {
            if ((int)status >= 0) return status;
            throw FromStatus(status, NativeMethods.Utf8(NativeMethods.hp_last_error()));
        }
    }

    /// <summary>HP_ERR_ARGUMENT: a buffer too small, a bad enum value, a missing argument.</summary>
    public sealed class HandposeArgumentException : HandposeException
    {
        public HandposeArgumentException(string message) : base(Status.ErrorArgument, message) { }
    }

    /// <summary>HP_ERR_INPUT: a bad frame (NaN position, more than 5 contacts, duplicate ids, a
    /// wrong channel count or validity flag). The stream's state is unchanged.</summary>
    public sealed class HandposeInputException : HandposeException
    {
        public HandposeInputException(string message) : base(Status.ErrorInput, message) { }
    }

    /// <summary>HP_ERR_KIND: an estimation model where a grasp-prediction model is needed, or
    /// the other way round.</summary>
    public sealed class HandposeModelKindException : HandposeException
    {
        public HandposeModelKindException(string message) : base(Status.ErrorKind, message) { }
    }

    /// <summary>A runtime file that cannot be used: missing/unreadable (ErrorIo), malformed
    /// (ErrorFormat), truncated, of a newer version, or corrupted (ErrorChecksum).</summary>
    public sealed class HandposeModelFileException : HandposeException
    {
        public HandposeModelFileException(Status status, string message) : base(status, message) { }
    }
}
