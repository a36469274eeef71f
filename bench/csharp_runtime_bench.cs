// The C# side of bench_runtime_csharp (csharp_runtime_bench.cpp): per-frame latency of the
// binding (P/Invoke into libhandpose_runtime.so under Mono) on the frames the C++ side wrote,
// timed with the same clock (CLOCK_THREAD_CPUTIME_ID, like bench_runtime). Prints one line per
// stream: name, frames, p50, p99, max (µs).
//   csharp_runtime_bench ESTIMATION_MODEL FRAMES_FILE... -- GRASP_MODEL MODE SAMPLES_FILE ... [frames N]
using System;
using System.Collections.Generic;
using System.IO;
using System.Runtime.InteropServices;
using Handpose.Runtime;

static class Bench
{
    [StructLayout(LayoutKind.Sequential)]
    struct Timespec { public long Sec, Nsec; }

    [DllImport("libc", EntryPoint = "clock_gettime")]
    static extern int ClockGettime(int clock, out Timespec t);
    const int ThreadCpuTime = 3;  // CLOCK_THREAD_CPUTIME_ID

    static double NowUs()
    {
        Timespec t;
        ClockGettime(ThreadCpuTime, out t);
        return t.Sec * 1e6 + t.Nsec * 1e-3;
    }

    static void Report(string name, double[] us)
    {
        Array.Sort(us);
        Func<double, double> q = p => us[Math.Min(us.Length - 1, (int)(p * us.Length))];
        Console.WriteLine(name + " " + us.Length + " " + q(0.5).ToString("R") + " " + q(0.99).ToString("R") + " " + us[us.Length - 1].ToString("R"));
    }

    static Contact[][] ReadFrames(string path)
    {
        var frames = new List<Contact[]>();
        using (var r = new BinaryReader(File.OpenRead(path)))
            while (r.BaseStream.Position < r.BaseStream.Length)
            {
                var f = new Contact[r.ReadInt32()];
                for (int c = 0; c < f.Length; ++c) f[c] = new Contact(r.ReadInt64(), r.ReadDouble(), r.ReadDouble());
                frames.Add(f);
            }
        return frames.ToArray();
    }

    static float[][] ReadSamples(string path)
    {
        var samples = new List<float[]>();
        using (var r = new BinaryReader(File.OpenRead(path)))
            while (r.BaseStream.Position < r.BaseStream.Length)
            {
                var s = new float[r.ReadInt32()];
                for (int c = 0; c < s.Length; ++c) s[c] = r.ReadSingle();
                samples.Add(s);
            }
        return samples.ToArray();
    }

    // args: frames N warmup W, then "estimate NAME MODEL FRAMES" and "predict NAME MODEL MODE SAMPLES" groups.
    static int Main(string[] args)
    {
        int n = int.Parse(args[0]), warmup = int.Parse(args[1]);
        for (int a = 2; a < args.Length;)
        {
            if (args[a] == "estimate")
            {
                string name = args[a + 1];
                var frames = ReadFrames(args[a + 3]);
                using (var model = Model.Load(args[a + 2]))
                using (var est = model.CreateEstimator())
                {
                    var pose = new double[model.NumDofs];
                    var us = new double[n];
                    FrameInfo info;
                    for (int i = 0; i < warmup; ++i) est.Update(frames[i % frames.Length], pose, out info);
                    est.Reset();
                    for (int i = 0; i < n; ++i)
                    {
                        var f = frames[i % frames.Length];
                        double t0 = NowUs();
                        est.Update(f, pose, out info);
                        us[i] = NowUs() - t0;
                    }
                    Report(name, us);
                    // The cost of crossing into the library alone: a call that does no work.
                    var empty = new Contact[0];
                    for (int i = 0; i < n; ++i)
                    {
                        double t0 = NowUs();
                        est.Update(empty, pose, out info);
                        us[i] = NowUs() - t0;
                    }
                    Report(name + "_empty_frame", us);
                }
                a += 4;
            }
            else if (args[a] == "predict")
            {
                string name = args[a + 1];
                var samples = ReadSamples(args[a + 4]);
                using (var model = Model.Load(args[a + 2]))
                using (var p = model.CreatePredictor(args[a + 3] == "streaming" ? PredictionMode.Streaming : PredictionMode.Windowed))
                {
                    var like = new float[model.NumClasses];
                    var us = new double[n];
                    for (int i = 0; i < warmup; ++i) p.Update(samples[i % samples.Length], like);
                    p.Reset();
                    for (int i = 0; i < n; ++i)
                    {
                        var s = samples[i % samples.Length];
                        double t0 = NowUs();
                        p.Update(s, like);
                        us[i] = NowUs() - t0;
                    }
                    Report(name, us);
                }
                a += 5;
            }
            else
            {
                Console.Error.WriteLine("unknown group " + args[a]);
                return 2;
            }
        }
        return 0;
    }
}
