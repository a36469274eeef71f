// Compile-only stand-ins for the few UnityEngine types the package's scripts use, so that
// mcs type-checks bindings/unity/com.handpose.runtime against them (tests/runtime/csharp.cmake).
// Nothing here runs: Unity itself is not available on this machine; the behaviour of the
// scripts' maths is tested in the plain binding.
using System;

namespace UnityEngine
{
    public class Object { public string name; }
    public class Component : Object { public Transform transform; }
    public class Behaviour : Component { public bool enabled; }
    public class MonoBehaviour : Behaviour { }
    public class ScriptableObject : Object { }
    public class TextAsset : Object { public byte[] bytes; }
    public struct Vector3
    {
        public float x, y, z;
        public Vector3(float x, float y, float z) { this.x = x; this.y = y; this.z = z; }
        public static Vector3 down { get { return new Vector3(0, -1, 0); } }
        public Vector3 normalized { get { return this; } }
    }
    public struct Vector2 { public float x, y; }
    public struct Quaternion
    {
        public float x, y, z, w;
        public Quaternion(float x, float y, float z, float w) { this.x = x; this.y = y; this.z = z; this.w = w; }
        public static Quaternion operator *(Quaternion a, Quaternion b) { return a; }
    }
    public class Transform : Component
    {
        public Vector3 position;
        public Quaternion rotation, localRotation;
        public Transform Find(string path) { return null; }
        public Vector3 TransformPoint(Vector3 p) { return p; }
        public Vector3 InverseTransformPoint(Vector3 p) { return p; }
        public Vector3 TransformDirection(Vector3 d) { return d; }
        public Vector3 InverseTransformDirection(Vector3 d) { return d; }
        public void SetPositionAndRotation(Vector3 p, Quaternion r) { }
    }
    public static class Debug { public static void LogWarning(object message) { } }
    public static class Screen { public static float dpi; public static int height; }
    public enum TouchPhase { Began, Moved, Stationary, Ended, Canceled }
    public struct Touch { public int fingerId; public Vector2 position; public TouchPhase phase; }
    public static class Input { public static int touchCount; public static Touch GetTouch(int i) { return default(Touch); } }
    public static class GUILayout { public static void Label(string text) { } }
    public sealed class TooltipAttribute : Attribute { public TooltipAttribute(string t) { } }
    public sealed class HeaderAttribute : Attribute { public HeaderAttribute(string t) { } }
    public sealed class ContextMenu : Attribute { public ContextMenu(string t) { } }
    public sealed class CreateAssetMenuAttribute : Attribute { public string menuName, fileName; }
}
