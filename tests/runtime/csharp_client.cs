// A console client of the C# binding (bindings/csharp), run under Debian's Mono by
// tests/runtime/csharp_client_test.cpp, which compares what it writes with the C++ runtime.
//   estimate MODEL FRAMES OUT     binary frames in (int32 k, k x (int64 id, f64 x, f64 y); k = -1: reset),
//                                 per frame out: status, frame info, the pose (f64)
//   predict MODEL MODE SAMPLES OUT  binary samples in (int32 n, n x f32; n = -1: reset),
//                                 per frame out: status, likelihoods (f32), grasp pose (f64)
//   templates MODEL OUT           int32 dofs, int32 classes, per class its grasp template (f64) through
//                                 the Span overload, then through the allocating one
//   errors EST GRASP DIR          bad input; one line per case: name, exception type, status, message
//   alloc EST FRAMES GRASP        managed bytes allocated over 10,000 frames after warm-up
//   header HEADER                 every hp_* function of the header has a P/Invoke with as many parameters
//   rig                           HandRig against explicit rotation matrices
using System;
using System.Collections.Generic;
using System.IO;
using System.Linq;
using System.Reflection;
using System.Runtime.InteropServices;
using System.Text.RegularExpressions;
using Handpose.Runtime;

static class Client
{
    static int Main(string[] args)
    {
        try
        {
            switch (args.Length > 0 ? args[0] : "")
            {
                case "estimate": return Estimate(args[1], args[2], args[3]);
                case "predict": return Predict(args[1], args[2], args[3], args[4]);
                case "templates": return Templates(args[1], args[2]);
                case "errors": return Errors(args[1], args[2], args[3]);
                case "alloc": return Alloc(args[1], args[2], args[3]);
                case "header": return Header(args[1]);
                case "rig": return Rig();
                default:
                    Console.Error.WriteLine("usage: csharp_client estimate|predict|templates|errors|alloc|header|rig ...");
                    return 2;
            }
        }
        catch (Exception e)
        {
            Console.Error.WriteLine("error: " + e.GetType().Name + ": " + e.Message);
            return 1;
        }
    }

    static List<Contact[]> ReadFrames(string path)
    {
        var frames = new List<Contact[]>();
        using (var r = new BinaryReader(File.OpenRead(path)))
            while (r.BaseStream.Position < r.BaseStream.Length)
            {
                int k = r.ReadInt32();
                if (k < 0) { frames.Add(null); continue; }
                var f = new Contact[k];
                for (int c = 0; c < k; ++c) f[c] = new Contact(r.ReadInt64(), r.ReadDouble(), r.ReadDouble());
                frames.Add(f);
            }
        return frames;
    }

    static List<float[]> ReadSamples(string path)
    {
        var samples = new List<float[]>();
        using (var r = new BinaryReader(File.OpenRead(path)))
            while (r.BaseStream.Position < r.BaseStream.Length)
            {
                int n = r.ReadInt32();
                if (n < 0) { samples.Add(null); continue; }
                var s = new float[n];
                for (int c = 0; c < n; ++c) s[c] = r.ReadSingle();
                samples.Add(s);
            }
        return samples;
    }

    static int Estimate(string modelPath, string framesPath, string outPath)
    {
        var frames = ReadFrames(framesPath);
        using (var model = Model.Load(modelPath))
        using (var est = model.CreateEstimator())
        using (var w = new BinaryWriter(File.Create(outPath)))
        {
            var pose = new double[model.NumDofs];
            w.Write(model.NumDofs);
            foreach (var f in frames)
            {
                if (f == null) { est.Reset(); continue; }
                FrameInfo info;
                Status status;
                try { status = est.Update(f, pose, out info); }
                catch (HandposeException e) { status = e.Status; info = default(FrameInfo); }
                w.Write((int)status);
                w.Write(info.NumContacts);
                w.Write(info.Relabelled ? 1 : 0);
                w.Write(info.Candidates);
                w.Write(info.FramesSinceRelabel);
                w.Write(info.Confidence);
                w.Write(info.LabelDistanceSq);
                for (int c = 0; c < Native.MaxContacts; ++c) w.Write(info.Finger(c));
                foreach (double v in pose) w.Write(v);
            }
        }
        return 0;
    }

    static int Predict(string modelPath, string mode, string samplesPath, string outPath)
    {
        var samples = ReadSamples(samplesPath);
        using (var model = Model.Load(modelPath))
        using (var p = model.CreatePredictor(mode == "streaming" ? PredictionMode.Streaming : PredictionMode.Windowed))
        using (var w = new BinaryWriter(File.Create(outPath)))
        {
            var like = new float[model.NumClasses];
            var pose = new double[model.NumDofs];
            try
            {
                var layout = VrLayout.FromChannels(model.ChannelNames);
                Console.WriteLine("vr_layout " + (layout.Hand ? "hand " : "") + (layout.Gaze ? "gaze " : "") + layout.NumChannels);
            }
            catch (ArgumentException e) { Console.WriteLine("vr_layout none: " + e.Message); }
            foreach (var s in samples)
            {
                if (s == null) { p.Reset(); continue; }
                Status status = Status.Ok;
                try
                {
                    p.Update(s, like);
                    if (pose.Length > 0) p.GraspPose(pose);
                }
                catch (HandposeException e) { status = e.Status; }
                w.Write((int)status);
                foreach (float v in like) w.Write(v);
                w.Write(Predictor.MostLikely(like));
                foreach (double v in pose) w.Write(v);
            }
        }
        return 0;
    }

    static int Templates(string modelPath, string outPath)
    {
        using (var model = Model.Load(modelPath))
        using (var w = new BinaryWriter(File.Create(outPath)))
        {
            w.Write(model.NumDofs);
            w.Write(model.NumClasses);
            // One more slot than needed, poisoned: a write past NumDofs would show.
            var pose = new double[model.NumDofs + 1];
            for (int c = 0; c < model.NumClasses; ++c)
            {
                pose[model.NumDofs] = -12345.0;
                model.GraspTemplate(c, pose);
                if (pose[model.NumDofs] != -12345.0) throw new Exception("GraspTemplate wrote past NumDofs");
                for (int d = 0; d < model.NumDofs; ++d) w.Write(pose[d]);
                double[] allocated = model.GraspTemplate(c);
                if (allocated.Length != model.NumDofs) throw new Exception("GraspTemplate(int) length " + allocated.Length);
                foreach (double v in allocated) w.Write(v);
            }
        }
        return 0;
    }

    static void Case(string name, Action action)
    {
        string line;
        try
        {
            action();
            line = "none\t0\t";
        }
        catch (HandposeException e) { line = e.GetType().Name + "\t" + (int)e.Status + "\t" + e.Message; }
        catch (ObjectDisposedException e) { line = e.GetType().Name + "\t0\t" + e.ObjectName; }
        Console.WriteLine(name + "\t" + line);
    }

    static int Errors(string estPath, string graspPath, string dir)
    {
        var est = Model.Load(estPath);
        var grasp = Model.Load(graspPath);
        Case("load_missing", () => Model.Load(Path.Combine(dir, "missing.hprt")));
        Case("load_null_path", () => Model.Load((string)null));
        Case("load_null_bytes", () => Model.Load((byte[])null));
        Case("load_empty_bytes", () => Model.Load(new byte[0]));
        Case("load_truncated", () => Model.Load(Path.Combine(dir, "truncated.hprt")));
        Case("load_corrupted", () => Model.Load(Path.Combine(dir, "corrupted.hprt")));
        Case("load_corrupted_memory", () => Model.Load(File.ReadAllBytes(Path.Combine(dir, "corrupted.hprt"))));
        Case("load_not_a_model", () => Model.Load(Path.Combine(dir, "text.hprt")));
        Case("estimator_from_grasp_model", () => grasp.CreateEstimator());
        Case("predictor_from_estimation_model", () => est.CreatePredictor(PredictionMode.Windowed));
        Case("predictor_bad_mode", () => grasp.CreatePredictor((PredictionMode)7));

        var e = est.CreateEstimator();
        var pose = new double[est.NumDofs];
        FrameInfo info;
        var two = new[] { new Contact(1, 1.0, 2.0), new Contact(2, 2.0, 2.5) };
        Case("update_null_pose", () => e.Update(two, 2, null, out info));
        Case("update_null_contacts", () => e.Update(null, 3, pose, out info));
        Case("update_count_past_array", () => e.Update(two, 3, pose, out info));
        Case("update_short_pose", () => e.Update(two, new double[3]));
        var six = new Contact[6];
        for (int c = 0; c < 6; ++c) six[c] = new Contact(10 + c, 1.0 + c, 2.0);
        Case("update_six_contacts", () => e.Update(six, pose));
        Case("update_nan", () => e.Update(new[] { new Contact(1, double.NaN, 2.0), new Contact(2, 2.0, 2.5) }, pose));
        Case("update_duplicate_ids", () => e.Update(new[] { new Contact(4, 1.0, 2.0), new Contact(4, 2.0, 2.5) }, pose));
        Case("set_units_undefined", () => e.SetUnits((Units)9));
        // The stream survives refused frames: a good frame still gives a pose.
        Case("update_after_errors", () => { if (e.Update(two, pose) != Status.Ok) throw new HandposeException(Status.ErrorInternal, "not ok"); });
        Case("update_empty_frame", () => { if (e.Update(new Contact[0], pose) != Status.NoContacts) throw new HandposeException(Status.ErrorInternal, "expected NoContacts"); });

        var p = grasp.CreatePredictor(PredictionMode.Streaming);
        var like = new float[grasp.NumClasses];
        var sample = new float[grasp.NumChannels];
        var gpose = new double[Math.Max(1, grasp.NumDofs)];
        Case("grasp_pose_before_update", () => p.GraspPose(gpose));
        Case("predict_null_sample", () => p.Update(null, like));
        Case("predict_null_likelihoods", () => p.Update(sample, null));
        Case("predict_wrong_channels", () => p.Update(new float[grasp.NumChannels + 1], like));
        var nan = new float[grasp.NumChannels];
        nan[1] = float.NaN;
        Case("predict_nan", () => p.Update(nan, like));
        Case("predict_short_likelihoods", () => p.Update(sample, new float[1]));
        var gtpl = new double[grasp.NumDofs];
        Case("template_negative_class", () => grasp.GraspTemplate(-1, gtpl));
        Case("template_class_past_end", () => grasp.GraspTemplate(grasp.NumClasses, gtpl));
        Case("template_short_buffer", () => grasp.GraspTemplate(0, new double[grasp.NumDofs - 1]));
        Case("template_empty_buffer", () => grasp.GraspTemplate(0, Span<double>.Empty));
        Case("template_estimation_model", () => est.GraspTemplate(0));
        using (var plain = Model.Load(Path.Combine(dir, "plain.hprt")))
            Case("template_no_templates", () => plain.GraspTemplate(0));

        // Dispose from another thread while this one streams: the call in progress finishes,
        // later calls throw ObjectDisposedException; never a crash or a use of freed memory.
        {
            var shared = est.CreateEstimator();
            var streaming = new System.Threading.ManualResetEvent(false);
            long calls = 0;
            var disposer = new System.Threading.Thread(() => { streaming.WaitOne(); System.Threading.Thread.Sleep(50); shared.Dispose(); });
            disposer.Start();
            Case("dispose_while_streaming", () =>
            {
                var poseT = new double[est.NumDofs];
                for (long i = 0; ; ++i)
                {
                    var f = new[] { new Contact(i / 3, 1.0 + 0.01 * (i % 7), 2.0), new Contact(i / 3 + 100000, 2.0, 2.5) };
                    shared.Update(f, poseT);
                    ++calls;
                    streaming.Set();
                }
            });
            disposer.Join();
            Console.WriteLine("dispose_while_streaming_calls\t" + (calls > 0 ? "some" : "none"));
        }
        // Objects never disposed are released by the finalizer (SafeHandle), in any order.
        for (int i = 0; i < 20; ++i)
        {
            var m = Model.Load(estPath);
            m.CreateEstimator();
            grasp.CreatePredictor(PredictionMode.Windowed);
        }
        GC.Collect();
        GC.WaitForPendingFinalizers();
        Case("after_finalizers", () => { if (e.Update(two, pose) != Status.Ok) throw new HandposeException(Status.ErrorInternal, "not ok"); });

        e.Dispose();
        e.Dispose();  // twice: harmless
        Case("estimator_after_dispose", () => e.Update(two, pose));
        Case("estimator_reset_after_dispose", () => e.Reset());
        p.Dispose();
        Case("predictor_after_dispose", () => p.Update(sample, like));
        // Estimators outlive their model (the native model is reference counted).
        var e2 = est.CreateEstimator();
        est.Dispose();
        Case("estimator_outlives_model", () => { if (e2.Update(two, pose) != Status.Ok) throw new HandposeException(Status.ErrorInternal, "not ok"); });
        Case("model_after_dispose", () => est.CreateEstimator());
        e2.Dispose();
        grasp.Dispose();
        Case("template_after_dispose", () => grasp.GraspTemplate(0, gtpl));
        Console.WriteLine("layout\t" + Marshal.SizeOf(typeof(Contact)) + "\t" + Marshal.SizeOf(typeof(FrameInfo)));
        return 0;
    }

    static int Alloc(string estPath, string framesPath, string graspPath)
    {
        var frames = ReadFrames(framesPath).Where(f => f != null && f.Length > 0).ToArray();
        const int Frames = 10000, WarmUp = 1000;
        using (var est = Model.Load(estPath))
        using (var grasp = Model.Load(graspPath))
        using (var e = est.CreateEstimator())
        using (var p = grasp.CreatePredictor(PredictionMode.Windowed))
        {
            var pose = new double[est.NumDofs];
            var like = new float[grasp.NumClasses];
            var gpose = new double[grasp.NumDofs];
            var rig = new HandRig(est.DofNames, StandardBones(est.DofNames));
            var rotations = new Quat[rig.NumBones];
            var rng = new Random(3);
            var samples = new float[64][];
            for (int i = 0; i < samples.Length; ++i)
            {
                samples[i] = new float[grasp.NumChannels];
                for (int c = 0; c < grasp.NumChannels; ++c) samples[i][c] = (float)(rng.NextDouble() * 200 - 100);
            }
            FrameInfo info;
            Vec3 root;
            long relabels = 0;
            Action<int> estimateFrame = i => { e.Update(frames[i % frames.Length], pose, out info); if (info.Relabelled) ++relabels; };
            // Span overloads on a slice of one reused array: the path a Unity script takes.
            var buffer = new Contact[Native.MaxContacts];
            for (int i = 0; i < WarmUp; ++i)
            {
                estimateFrame(i);
                p.Update(samples[i % samples.Length], like);
                p.GraspPose(gpose);
                rig.Apply(pose, rotations, out root);
            }
            long before = GC.GetAllocatedBytesForCurrentThread();
            for (int i = 0; i < Frames; ++i)
            {
                var f = frames[i % frames.Length];
                f.CopyTo(buffer, 0);
                e.Update(new ReadOnlySpan<Contact>(buffer, 0, f.Length), pose, out info);
                if (info.Relabelled) ++relabels;
            }
            long estimator = GC.GetAllocatedBytesForCurrentThread() - before;
            before = GC.GetAllocatedBytesForCurrentThread();
            for (int i = 0; i < Frames; ++i)
            {
                p.Update(samples[i % samples.Length], like);
                p.GraspPose(gpose);
            }
            long predictor = GC.GetAllocatedBytesForCurrentThread() - before;
            before = GC.GetAllocatedBytesForCurrentThread();
            for (int i = 0; i < Frames; ++i) rig.Apply(pose, rotations, out root);
            long rigBytes = GC.GetAllocatedBytesForCurrentThread() - before;
            // The counter can see a per-frame allocation: one double[48] per frame.
            before = GC.GetAllocatedBytesForCurrentThread();
            double sink = 0;
            for (int i = 0; i < Frames; ++i) sink += new double[est.NumDofs][0];
            long control = GC.GetAllocatedBytesForCurrentThread() - before;
            Console.WriteLine("frames " + Frames + " relabels " + relabels);
            Console.WriteLine("estimator_bytes " + estimator);
            Console.WriteLine("predictor_bytes " + predictor);
            Console.WriteLine("rig_bytes " + rigBytes);
            Console.WriteLine("control_bytes " + control + (sink == 0 ? "" : " ?"));
        }
        return 0;
    }

    // Bones bound with the identity-like mirror (x -> x, y -> y, z -> -z) for every joint of the pose.
    static BoneBinding[] StandardBones(IReadOnlyList<string> dofNames)
    {
        var joints = new List<string>();
        foreach (var n in dofNames)
        {
            string j = n.Substring(0, n.LastIndexOf('_'));
            if (!joints.Contains(j)) joints.Add(j);
        }
        return joints.Select(j => new BoneBinding(j, new AxisMap(Axis.PosX, Axis.PosY, Axis.NegZ))).ToArray();
    }

    static int Header(string headerPath)
    {
        string text = File.ReadAllText(headerPath);
        text = Regex.Replace(text, @"/\*.*?\*/", " ", RegexOptions.Singleline);
        text = Regex.Replace(text, @"//[^\n]*", " ");
        var declared = new Dictionary<string, int>();
        foreach (Match m in Regex.Matches(text, @"HP_API\s+[^;{]*?\b(hp_\w+)\s*\(([^)]*)\)\s*;"))
        {
            string parameters = m.Groups[2].Value.Trim();
            declared[m.Groups[1].Value] = parameters == "void" || parameters == "" ? 0 : parameters.Split(',').Length;
        }
        var native = typeof(Model).Assembly.GetType("Handpose.Runtime.NativeMethods", true);
        var bound = new Dictionary<string, int>();
        foreach (var method in native.GetMethods(BindingFlags.Static | BindingFlags.NonPublic | BindingFlags.Public))
            if ((method.Attributes & MethodAttributes.PinvokeImpl) != 0) bound[method.Name] = method.GetParameters().Length;
        int problems = 0;
        foreach (var kv in declared)
        {
            int n;
            if (!bound.TryGetValue(kv.Key, out n)) { Console.WriteLine("missing in the binding: " + kv.Key); ++problems; }
            else if (n != kv.Value) { Console.WriteLine(kv.Key + ": header has " + kv.Value + " parameters, binding " + n); ++problems; }
        }
        foreach (var name in bound.Keys)
            if (!declared.ContainsKey(name)) { Console.WriteLine("not in the header: " + name); ++problems; }
        Console.WriteLine("header functions " + declared.Count + " bound " + bound.Count + " problems " + problems);
        return problems == 0 && declared.Count > 0 ? 0 : 1;
    }

    // ---- HandRig against explicit matrices -------------------------------------------------

    static double[,] Elementary(int axis, double angle)
    {
        double c = Math.Cos(angle), s = Math.Sin(angle);
        var r = new double[3, 3];
        int a = (axis + 1) % 3, b = (axis + 2) % 3;
        r[axis, axis] = 1;
        r[a, a] = c; r[a, b] = -s;
        r[b, a] = s; r[b, b] = c;
        return r;
    }

    static double[,] Mul(double[,] x, double[,] y)
    {
        var z = new double[3, 3];
        for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) for (int k = 0; k < 3; ++k) z[i, j] += x[i, k] * y[k, j];
        return z;
    }

    static double[,] T(double[,] x)
    {
        var t = new double[3, 3];
        for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) t[i, j] = x[j, i];
        return t;
    }

    static double[,] QuatMatrix(Quat q)
    {
        double x = q.X, y = q.Y, z = q.Z, w = q.W;
        return new double[,] {
            { 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w) },
            { 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w) },
            { 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y) } };
    }

    static double MaxDiff(double[,] a, double[,] b)
    {
        double d = 0;
        for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) d = Math.Max(d, Math.Abs(a[i, j] - b[i, j]));
        return d;
    }

    static int Rig()
    {
        var names = new[] { "root_tx", "root_ty", "root_tz", "root_rz", "root_ry", "root_rx", "index_mcp_rz", "index_mcp_ry",
                            "index_mcp_rx", "index_pip_ry", "thumb_cmc_rz", "thumb_cmc_ry", "thumb_cmc_rx" };
        var maps = new[] { new AxisMap(Axis.PosX, Axis.PosY, Axis.NegZ), new AxisMap(Axis.NegY, Axis.PosX, Axis.NegZ),
                           new AxisMap(Axis.PosZ, Axis.NegX, Axis.PosY), new AxisMap(Axis.NegX, Axis.NegZ, Axis.PosY) };
        var rng = new Random(11);
        double worst = 0;
        for (int trial = 0; trial < 200; ++trial)
        {
            var bones = new[] { new BoneBinding("root", maps[trial % 4]), new BoneBinding("index_mcp", maps[(trial + 1) % 4]),
                                new BoneBinding("index_pip", maps[(trial + 2) % 4]), new BoneBinding("thumb_cmc", maps[(trial + 3) % 4]) };
            var rig = new HandRig(names, bones);
            var pose = new double[names.Length];
            for (int d = 0; d < pose.Length; ++d) pose[d] = d < 3 ? rng.NextDouble() * 40 - 20 : rng.NextDouble() * 2 * Math.PI - Math.PI;
            var q = new Quat[4];
            Vec3 root;
            rig.Apply(pose, q, out root);
            // Joint rotations R = Rz Ry Rx (a single ry for index_pip), conjugated into the bone frame.
            double[,] Rroot = Mul(Mul(Elementary(2, pose[3]), Elementary(1, pose[4])), Elementary(0, pose[5]));
            double[,] Rmcp = Mul(Mul(Elementary(2, pose[6]), Elementary(1, pose[7])), Elementary(0, pose[8]));
            double[,] Rpip = Elementary(1, pose[9]);
            double[,] Rcmc = Mul(Mul(Elementary(2, pose[10]), Elementary(1, pose[11])), Elementary(0, pose[12]));
            double[,] M = HandRig.TabletToUnity.Matrix();
            var expected = new[] { Mul(Mul(M, Rroot), T(bones[0].Axes.Matrix())),
                                   Mul(Mul(bones[1].Axes.Matrix(), Rmcp), T(bones[1].Axes.Matrix())),
                                   Mul(Mul(bones[2].Axes.Matrix(), Rpip), T(bones[2].Axes.Matrix())),
                                   Mul(Mul(bones[3].Axes.Matrix(), Rcmc), T(bones[3].Axes.Matrix())) };
            for (int b = 0; b < 4; ++b) worst = Math.Max(worst, MaxDiff(QuatMatrix(q[b]), expected[b]));
            worst = Math.Max(worst, Math.Abs(root.X - 0.01 * pose[0]));
            worst = Math.Max(worst, Math.Abs(root.Y + 0.01 * pose[2]));
            worst = Math.Max(worst, Math.Abs(root.Z + 0.01 * pose[1]));
            double[,] rm = QuatMatrix(HandRig.FromMatrix(expected[trial % 4]));
            worst = Math.Max(worst, MaxDiff(rm, expected[trial % 4]));
        }
        Console.WriteLine("rig max_abs_error " + worst.ToString("R"));
        // Physical meaning: +90° flexion (index_pip_ry) turns the bone's fingertip axis towards
        // the palm (handpose -z), which the standard map sends to Unity's +z of the bone.
        var std = new HandRig(names, new[] { new BoneBinding("index_pip", new AxisMap(Axis.PosX, Axis.PosY, Axis.NegZ)) });
        var one = new Quat[1];
        var flex = new double[names.Length];
        flex[9] = Math.PI / 2;
        Vec3 unused;
        std.Apply(flex, one, out unused);
        double[,] r = QuatMatrix(one[0]);
        bool palmar = Math.Abs(r[0, 0]) < 1e-12 && Math.Abs(r[1, 0]) < 1e-12 && Math.Abs(r[2, 0] - 1) < 1e-12;
        Console.WriteLine("flexion_to_palm " + (palmar ? "ok" : "wrong"));
        // The root in the tablet anchor: the wrist 3 cm above the screen is 0.03 m up in Unity.
        var rootOnly = new HandRig(names, new[] { new BoneBinding("root", new AxisMap(Axis.PosX, Axis.PosY, Axis.NegZ)) });
        var above = new double[names.Length];
        above[2] = -3;
        Vec3 pos;
        rootOnly.Apply(above, one, out pos);
        bool up = Math.Abs(pos.Y - 0.03) < 1e-15 && pos.X == 0 && pos.Z == 0;
        Console.WriteLine("above_screen_is_up " + (up ? "ok" : "wrong"));
        string refused = "none";
        try { new HandRig(names, new[] { new BoneBinding("index_mcp", new AxisMap(Axis.PosX, Axis.PosY, Axis.PosZ)) }); }
        catch (ArgumentException e) { refused = e.Message; }
        Console.WriteLine("proper_map_refused " + refused);
        // VR input: head-local Unity metres -> head-mounted Leap millimetres (z towards the user).
        var vr = VrLayout.FromChannels(Enumerable.Range(0, 24).Select(i => "hand_" + i + "_mm")
                                           .Concat(new[] { "gaze_x_mm", "gaze_y_mm", "gaze_z_mm" }).ToArray());
        var vrSample = new float[27];
        var vrTips = new Vec3[5];
        for (int t = 0; t < 5; ++t) vrTips[t] = new Vec3(0.01 * t, 0.02, 0.3);
        VrInput.Fill(vr, vrSample, new Vec3(0.1, -0.2, 0.4), new Vec3(0.1, -0.15, 0.35), new Vec3(0, -1, 0), vrTips,
                     new Vec3(0.5, 0.25, 1.0), 2.0);
        float[] expectedVr = { 100, -200, -400, 100, -150, -350, 100, -152, -350, 0, 20, -300, 10, 20, -300, 20, 20, -300,
                               30, 20, -300, 40, 20, -300, 500, 250, -1000 };
        double vrError = 0;
        for (int k = 0; k < 27; ++k) vrError = Math.Max(vrError, Math.Abs(vrSample[k] - expectedVr[k]));
        Console.WriteLine("vr_fill max_abs_error_mm " + vrError.ToString("R") + " layout " + vr.Hand + " " + vr.Gaze);
        bool vrOk = vrError < 1e-4 && vr.Hand && vr.Gaze;
        return worst < 1e-12 && palmar && up && refused != "none" && vrOk ? 0 : 1;
    }
}
