#include "handpose/gaze/video.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "cv_image.hpp"
#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/eyetracking/gaze.hpp"

namespace handpose::gaze {
namespace fs = std::filesystem;

double VideoInfo::end_time_s() const {
  if (frame_times_s.empty()) return 0;
  const double dt = frame_times_s.size() >= 2
                        ? (frame_times_s.back() - frame_times_s.front()) / static_cast<double>(frame_times_s.size() - 1)
                        : (fps > 0 ? 1.0 / fps : 0.0);
  return frame_times_s.back() + dt;
}

namespace {

cv::VideoCapture OpenCapture(const fs::path& video) {
  if (!fs::exists(video)) throw IoError(fmt::format("{}: no such video file", video.string()));
  if (fs::is_directory(video)) throw InputError::At(video.string(), "", "a video file", "a folder");
  cv::VideoCapture cap;
  // FFmpeg reads practically every container; OpenCV's own MJPEG reader is the
  // fallback. CAP_ANY is not tried: its GStreamer and image-sequence probes flood
  // stderr for a file that is simply not a video.
  for (int api : {cv::CAP_FFMPEG, cv::CAP_OPENCV_MJPEG}) {
    try {
      if (cap.open(video.string(), api)) break;
    } catch (const cv::Exception&) {
      // try the next backend
    }
  }
  if (!cap.isOpened())
    throw InputError::At(video.string(), "", "a video OpenCV can open (AVI/MP4/MKV, MJPG/H.264/...)",
                         "a file no OpenCV backend could open");
  return cap;
}

// Text timestamps: one number per line; a first line that is not a number is a header.
std::vector<double> ReadTextTimestamps(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError(fmt::format("{}: cannot open timestamps file", path.string()));
  std::vector<double> t;
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    const std::string first = line.substr(0, line.find_first_of(",\t "));
    char* end = nullptr;
    const double v = std::strtod(first.c_str(), &end);
    if (end == first.c_str() || *end != '\0') {
      if (line_no == 1) continue;  // header
      throw InputError::At(path.string(), fmt::format("line {}", line_no), "a time in seconds", "'" + first + "'");
    }
    t.push_back(v);
  }
  return t;
}

}  // namespace

VideoInfo ProbeVideo(const fs::path& video, const VideoOptions& options) {
  cv::VideoCapture cap = OpenCapture(video);
  VideoInfo info;
  info.source = video;
  info.fps = options.fps ? *options.fps : cap.get(cv::CAP_PROP_FPS);
  cv::Mat frame;
  std::int64_t n = 0;
  while (true) {
    bool ok = false;
    try {
      ok = cap.read(frame);
    } catch (const cv::Exception& e) {
      throw InputError::At(video.string(), fmt::format("frame {}", n), "a decodable frame", e.what());
    }
    if (!ok || frame.empty()) break;
    if (n == 0) {
      info.width_px = frame.cols;
      info.height_px = frame.rows;
    } else if (frame.cols != info.width_px || frame.rows != info.height_px) {
      throw InputError::At(video.string(), fmt::format("frame {}", n),
                           fmt::format("{}x{} like frame 0", info.width_px, info.height_px),
                           fmt::format("{}x{}", frame.cols, frame.rows));
    }
    ++n;
  }
  info.num_frames = n;
  if (n == 0) throw InputError::At(video.string(), "frame 0", "at least one decodable frame", "none");
  const double container_count = cap.get(cv::CAP_PROP_FRAME_COUNT);
  // A container announcing clearly more frames than decode means a truncated file.
  if (container_count > 0 && static_cast<double>(n) < container_count - 1)
    throw InputError::At(video.string(), fmt::format("frame {}", n),
                         fmt::format("{} frames (the container's count)", static_cast<std::int64_t>(container_count)),
                         fmt::format("decoding stopped after {} frames (truncated or corrupt video)", n));

  if (!options.timestamps.empty()) {
    const fs::path& ts = options.timestamps;
    if (!fs::exists(ts)) throw IoError(fmt::format("{}: no such timestamps file", ts.string()));
    info.frame_times_s = ts.extension() == ".npy" ? io::ReadPupilTimestamps(ts) : ReadTextTimestamps(ts);
    info.time_source = "timestamps file " + ts.string();
    if (static_cast<std::int64_t>(info.frame_times_s.size()) != n)
      throw InputError::At(video.string(), fmt::format("frame {}", std::min<std::int64_t>(n, info.frame_times_s.size())),
                           fmt::format("one frame per timestamp in {} ({} timestamps)", ts.string(),
                                       info.frame_times_s.size()),
                           fmt::format("{} decodable frames", n));
    for (std::size_t k = 0; k < info.frame_times_s.size(); ++k) {
      const double t = info.frame_times_s[k];
      if (!std::isfinite(t) || (k > 0 && !(t > info.frame_times_s[k - 1])))
        throw InputError::At(ts.string(), fmt::format("timestamp {}", k), "finite, strictly increasing frame times",
                             fmt::format("{} after {}", t, k > 0 ? info.frame_times_s[k - 1] : NAN));
    }
  } else {
    if (!(info.fps > 0) || !std::isfinite(info.fps))
      throw InputError::At(video.string(), "", "a frame rate in the container (or an fps override / timestamps file)",
                           fmt::format("{}", info.fps));
    info.frame_times_s.resize(static_cast<std::size_t>(n));
    for (std::int64_t k = 0; k < n; ++k)
      info.frame_times_s[static_cast<std::size_t>(k)] = options.start_time_s + static_cast<double>(k) / info.fps;
    info.time_source = fmt::format("container fps {:.4f}", info.fps);
  }
  return info;
}

struct VideoReader::Impl {
  fs::path path;
  cv::VideoCapture cap;
  std::int64_t position = 0;
};

VideoReader::VideoReader(const fs::path& video) : impl_(std::make_unique<Impl>()) {
  impl_->path = video;
  impl_->cap = OpenCapture(video);
}
VideoReader::~VideoReader() = default;
VideoReader::VideoReader(VideoReader&&) noexcept = default;
VideoReader& VideoReader::operator=(VideoReader&&) noexcept = default;

bool VideoReader::Next(Image* frame) {
  cv::Mat m;
  bool ok = false;
  try {
    ok = impl_->cap.read(m);
  } catch (const cv::Exception& e) {
    throw InputError::At(impl_->path.string(), fmt::format("frame {}", impl_->position), "a decodable frame", e.what());
  }
  if (!ok || m.empty()) return false;
  *frame = internal::FromMat(m);
  ++impl_->position;
  return true;
}

std::int64_t VideoReader::position() const { return impl_->position; }

void WriteMjpgVideo(const fs::path& path, const std::vector<Image>& frames, double fps) {
  if (frames.empty()) throw Error("WriteMjpgVideo: no frames");
  AtomicOutput out(path);
  // OpenCV picks the container from the extension: keep it on the temporary.
  const fs::path temp = out.temp_path().string() + path.extension().string();
  {
    cv::VideoWriter writer(temp.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
                           cv::Size(frames[0].width_px, frames[0].height_px), true);
    if (!writer.isOpened()) throw IoError(fmt::format("{}: OpenCV cannot write an MJPG video", path.string()));
    for (const Image& f : frames) writer.write(internal::ToMat(f));
  }
  fs::rename(temp, out.temp_path());
  out.Commit();
}

}  // namespace handpose::gaze
