#include "atu/io/video_io.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/io/image_io.h"

namespace atu::io {
namespace fs = std::filesystem;

namespace {

constexpr const char* kReadStage = "video read";
constexpr const char* kWriteStage = "video write";

std::string av_error_text(int code) {
  char buffer[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, buffer, sizeof(buffer));
  return buffer;
}

std::string lower_extension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

// The last run of digits in a file name, or -1.
long long frame_number(const std::string& name) {
  long long value = -1;
  for (size_t i = 0; i < name.size();) {
    if (std::isdigit(static_cast<unsigned char>(name[i]))) {
      size_t j = i;
      while (j < name.size() && std::isdigit(static_cast<unsigned char>(name[j]))) ++j;
      value = std::stoll(name.substr(i, std::min<size_t>(j - i, 17)));
      i = j;
    } else {
      ++i;
    }
  }
  return value;
}

// FFmpeg logs to stderr by default; atu's log decides what the user sees.
void quiet_ffmpeg() {
  static bool once = [] {
    av_log_set_level(AV_LOG_ERROR);
    return true;
  }();
  (void)once;
}

}  // namespace

bool is_video_path(const fs::path& path) {
  const std::string ext = lower_extension(path);
  return ext == ".mp4" || ext == ".webm" || ext == ".avi" || ext == ".mov" || ext == ".mkv" || ext == ".gif" ||
         ext == ".m4v";
}

std::vector<fs::path> list_frame_files(const fs::path& folder) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    if (entry.is_regular_file() && is_image_path(entry.path())) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
    const long long na = frame_number(a.filename().string()), nb = frame_number(b.filename().string());
    if (na != nb) return na < nb;
    return a.filename().string() < b.filename().string();
  });
  return files;
}

// ---------------------------------------------------------------------------------------------
struct VideoReader::Impl {
  std::string path;
  VideoInfo info;
  // A folder of frames.
  std::vector<fs::path> files;
  size_t next_file = 0;
  bool folder = false;
  // A video file.
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  SwsContext* sws = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  int stream = -1;
  bool flushing = false;
  bool done = false;
  bool truncated = false;

  ~Impl() {
    sws_freeContext(sws);
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&codec);
    avformat_close_input(&format);
  }

  void open_file() {
    quiet_ffmpeg();
    int r = avformat_open_input(&format, path.c_str(), nullptr, nullptr);
    if (r < 0) fail(ErrorCode::kBadFormat, kReadStage, path, "not a readable video: {}", av_error_text(r));
    r = avformat_find_stream_info(format, nullptr);
    if (r < 0) fail(ErrorCode::kBadFormat, kReadStage, path, "cannot read stream info: {}", av_error_text(r));
    const AVCodec* decoder = nullptr;
    stream = av_find_best_stream(format, AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
    if (stream == AVERROR_STREAM_NOT_FOUND) fail(ErrorCode::kBadFormat, kReadStage, path, "has no video stream");
    if (stream < 0 || !decoder) fail(ErrorCode::kUnsupported, kReadStage, path, "no decoder for its video stream");
    AVStream* st = format->streams[stream];
    codec = avcodec_alloc_context3(decoder);
    avcodec_parameters_to_context(codec, st->codecpar);
    codec->thread_count = 0;
    r = avcodec_open2(codec, decoder, nullptr);
    if (r < 0) fail(ErrorCode::kUnsupported, kReadStage, path, "cannot open the {} decoder: {}", decoder->name, av_error_text(r));
    frame = av_frame_alloc();
    packet = av_packet_alloc();

    info.width = st->codecpar->width;
    info.height = st->codecpar->height;
    info.codec = decoder->name;
    const AVRational rate = av_guess_frame_rate(format, st, nullptr);
    info.fps = rate.num > 0 && rate.den > 0 ? av_q2d(rate) : 0.0;
    if (!(info.fps > 0) || info.fps > 1000) {
      spdlog::warn("{}: no usable frame rate in the container, assuming 30 fps", path);
      info.fps = 30.0;
    }
    info.frame_count = st->nb_frames;
    if (info.frame_count <= 0 && format->duration > 0) {
      info.frame_count = static_cast<int64_t>(std::llround(format->duration * info.fps / AV_TIME_BASE));
    }
    if (info.width <= 0 || info.height <= 0) fail(ErrorCode::kBadFormat, kReadStage, path, "video stream has no frame size");
  }

  void open_folder(double fps) {
    folder = true;
    files = list_frame_files(path);
    if (files.empty()) fail(ErrorCode::kBadFormat, kReadStage, path, "folder holds no PNG/JPEG frames");
    const Image first = read_image(files.front());
    info.width = first.width;
    info.height = first.height;
    info.fps = fps;
    info.frame_count = static_cast<int64_t>(files.size());
    info.codec = "image frames";
  }

  void convert(Image& rgb) {
    const int w = frame->width, h = frame->height;
    sws = sws_getCachedContext(sws, w, h, static_cast<AVPixelFormat>(frame->format), w, h, AV_PIX_FMT_RGB24,
                               SWS_BILINEAR, nullptr, nullptr, nullptr);
    if (!sws) fail(ErrorCode::kUnsupported, kReadStage, path, "cannot convert pixel format {}", frame->format);
    rgb = Image(w, h, 3);
    uint8_t* dst[4] = {rgb.pixels.data(), nullptr, nullptr, nullptr};
    int dst_stride[4] = {3 * w, 0, 0, 0};
    sws_scale(sws, frame->data, frame->linesize, 0, h, dst, dst_stride);
  }

  bool read_frame(Image& rgb) {
    while (!done) {
      int r = avcodec_receive_frame(codec, frame);
      if (r == 0) {
        convert(rgb);
        av_frame_unref(frame);
        return true;
      }
      if (r == AVERROR_EOF) break;
      if (r != AVERROR(EAGAIN)) {
        truncated = true;
        break;
      }
      if (flushing) break;
      r = av_read_frame(format, packet);
      if (r < 0) {
        if (r != AVERROR_EOF) truncated = true;
        avcodec_send_packet(codec, nullptr);
        flushing = true;
        continue;
      }
      if (packet->stream_index == stream) {
        r = avcodec_send_packet(codec, packet);
        if (r < 0 && r != AVERROR(EAGAIN)) truncated = true;  // a damaged packet: keep going
      }
      av_packet_unref(packet);
    }
    done = true;
    return false;
  }
};

VideoReader::VideoReader(const fs::path& path, double folder_fps) : impl_(std::make_unique<Impl>()) {
  impl_->path = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(ErrorCode::kNotFound, kReadStage, path.string(), "no such file or folder");
  if (fs::is_directory(path, ec)) {
    impl_->open_folder(folder_fps);
    return;
  }
  if (fs::file_size(path, ec) == 0) fail(ErrorCode::kBadFormat, kReadStage, path.string(), "file is empty");
  impl_->open_file();
}

VideoReader::~VideoReader() = default;

const VideoInfo& VideoReader::info() const { return impl_->info; }
bool VideoReader::truncated() const { return impl_->truncated; }

bool VideoReader::read(Image& rgb) {
  if (impl_->folder) {
    if (impl_->next_file >= impl_->files.size()) return false;
    rgb = read_image(impl_->files[impl_->next_file++]);
    if (rgb.width != impl_->info.width || rgb.height != impl_->info.height) {
      fail(ErrorCode::kBadFormat, kReadStage, impl_->files[impl_->next_file - 1].string(),
           "frame is {}x{}, the first frame is {}x{}", rgb.width, rgb.height, impl_->info.width, impl_->info.height);
    }
    return true;
  }
  return impl_->read_frame(rgb);
}

Video read_video(const fs::path& path, int max_frames, double folder_fps) {
  VideoReader reader(path, folder_fps);
  Video video;
  video.fps = reader.info().fps;
  Image frame;
  while ((max_frames < 0 || static_cast<int>(video.frames.size()) < max_frames) && reader.read(frame)) {
    video.frames.push_back(std::move(frame));
  }
  video.truncated = reader.truncated();
  if (video.frames.empty()) {
    fail(ErrorCode::kBadFormat, kReadStage, path.string(), "no decodable frames{}", video.truncated ? " (file is damaged or truncated)" : "");
  }
  if (video.truncated) {
    spdlog::warn("{}: video is damaged or truncated; using the {} frames decoded before the damage", path.string(),
                 video.frames.size());
  }
  return video;
}

// ---------------------------------------------------------------------------------------------
struct VideoWriter::Impl {
  std::unique_ptr<AtomicOutput> output;
  std::string path;
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVStream* stream = nullptr;
  SwsContext* sws = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  int width = 0, height = 0;                  // input size
  int encoded_width = 0, encoded_height = 0;  // padded to even where the codec needs it
  // RGB at the encoded size, 64-byte aligned: swscale's SIMD paths depend on the source's
  // alignment, and a heap-dependent alignment made the same frames encode differently.
  std::vector<uint8_t> padded_storage;
  uint8_t* padded = nullptr;
  int64_t next_pts = 0;
  bool io_open = false;
  bool closed = false;

  ~Impl() {
    if (io_open) avio_closep(&format->pb);
    sws_freeContext(sws);
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&codec);
    avformat_free_context(format);
  }

  void check(int r, const char* what) {
    if (r < 0) {
      const ErrorCode code = r == AVERROR(ENOSPC) || r == AVERROR(EIO) ? ErrorCode::kIo : ErrorCode::kInternal;
      fail(code, kWriteStage, path, "{} failed: {}", what, av_error_text(r));
    }
  }

  void drain(bool flush) {
    check(avcodec_send_frame(codec, flush ? nullptr : frame), "encoding");
    for (;;) {
      const int r = avcodec_receive_packet(codec, packet);
      if (r == AVERROR(EAGAIN) || r == AVERROR_EOF) break;
      check(r, "encoding");
      av_packet_rescale_ts(packet, codec->time_base, stream->time_base);
      packet->stream_index = stream->index;
      const int w = av_interleaved_write_frame(format, packet);
      if (w < 0) {
        fail(ErrorCode::kIo, kWriteStage, path, "cannot write (disk full?): {}", av_error_text(w));
      }
    }
  }
};

VideoWriter::VideoWriter(const fs::path& path, int width, int height, double fps, int crf)
    : impl_(std::make_unique<Impl>()) {
  quiet_ffmpeg();
  Impl& m = *impl_;
  m.path = path.string();
  if (width <= 0 || height <= 0) fail(ErrorCode::kBadValue, kWriteStage, m.path, "frame size {}x{} is empty", width, height);
  if (!(fps > 0) || fps > 1000) fail(ErrorCode::kBadValue, kWriteStage, m.path, "frame rate {} is not in (0, 1000]", fps);
  const std::string ext = lower_extension(path);
  AVCodecID codec_id = AV_CODEC_ID_NONE;
  const char* codec_name = nullptr;
  AVPixelFormat pixel_format = AV_PIX_FMT_YUV420P;
  if (ext == ".mp4" || ext == ".mov" || ext == ".mkv" || ext == ".m4v") {
    codec_id = AV_CODEC_ID_H264;
    codec_name = "libx264";
  } else if (ext == ".webm") {
    codec_id = AV_CODEC_ID_VP9;
    codec_name = "libvpx-vp9";
  } else if (ext == ".avi") {
    codec_id = AV_CODEC_ID_MPEG4;
  } else if (ext == ".gif") {
    codec_id = AV_CODEC_ID_GIF;
    pixel_format = AV_PIX_FMT_RGB8;
  } else {
    fail(ErrorCode::kUnsupported, kWriteStage, m.path, "unknown video extension '{}' (write .mp4, .mov, .mkv, .webm, .avi or .gif)", ext);
  }
  const AVCodec* encoder = codec_name ? avcodec_find_encoder_by_name(codec_name) : nullptr;
  if (!encoder) encoder = avcodec_find_encoder(codec_id);
  if (!encoder) fail(ErrorCode::kUnsupported, kWriteStage, m.path, "this FFmpeg has no encoder for {}", avcodec_get_name(codec_id));

  m.output = std::make_unique<AtomicOutput>(path, kWriteStage);
  const std::string temp = m.output->temp_path().string();
  m.check(avformat_alloc_output_context2(&m.format, nullptr, nullptr, temp.c_str()), "choosing the container");
  m.width = width;
  m.height = height;
  const bool even = pixel_format == AV_PIX_FMT_YUV420P;
  m.encoded_width = even ? (width + 1) / 2 * 2 : width;
  m.encoded_height = even ? (height + 1) / 2 * 2 : height;

  m.stream = avformat_new_stream(m.format, nullptr);
  m.codec = avcodec_alloc_context3(encoder);
  const AVRational rate = av_d2q(fps, 100000);
  m.codec->width = m.encoded_width;
  m.codec->height = m.encoded_height;
  m.codec->pix_fmt = pixel_format;
  m.codec->time_base = av_inv_q(rate);
  m.codec->framerate = rate;
  m.codec->gop_size = 30;
  m.codec->thread_count = 0;
  if (codec_id == AV_CODEC_ID_H264) {
    // One encoder thread: x264's threaded encode gave different bytes for the same frames
    // when the machine was busy, and atu's videos (references, previews) must be reproducible.
    m.codec->thread_count = 1;
    av_opt_set(m.codec->priv_data, "crf", std::to_string(crf).c_str(), 0);
    av_opt_set(m.codec->priv_data, "preset", "fast", 0);
  } else if (codec_id == AV_CODEC_ID_VP9) {
    m.codec->bit_rate = 0;
    av_opt_set(m.codec->priv_data, "crf", std::to_string(std::clamp(crf + 12, 0, 63)).c_str(), 0);
    av_opt_set(m.codec->priv_data, "deadline", "realtime", 0);
    av_opt_set(m.codec->priv_data, "cpu-used", "8", 0);
  } else if (codec_id == AV_CODEC_ID_MPEG4) {
    m.codec->flags |= AV_CODEC_FLAG_QSCALE;
    m.codec->global_quality = FF_QP2LAMBDA * 2;
  }
  if (m.format->oformat->flags & AVFMT_GLOBALHEADER) m.codec->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  int r = avcodec_open2(m.codec, encoder, nullptr);
  if (r < 0) fail(ErrorCode::kUnsupported, kWriteStage, m.path, "cannot open the {} encoder: {}", encoder->name, av_error_text(r));
  m.check(avcodec_parameters_from_context(m.stream->codecpar, m.codec), "configuring the stream");
  m.stream->time_base = m.codec->time_base;
  m.stream->avg_frame_rate = rate;

  r = avio_open(&m.format->pb, temp.c_str(), AVIO_FLAG_WRITE);
  if (r < 0) fail(ErrorCode::kIo, kWriteStage, m.path, "cannot open for writing: {}", av_error_text(r));
  m.io_open = true;
  AVDictionary* options = nullptr;
  if (ext == ".mp4" || ext == ".mov" || ext == ".m4v") av_dict_set(&options, "movflags", "+faststart", 0);
  r = avformat_write_header(m.format, &options);
  av_dict_free(&options);
  m.check(r, "writing the header");

  m.frame = av_frame_alloc();
  m.frame->format = pixel_format;
  m.frame->width = m.encoded_width;
  m.frame->height = m.encoded_height;
  m.check(av_frame_get_buffer(m.frame, 0), "allocating a frame");
  m.packet = av_packet_alloc();
  m.sws = sws_getContext(m.encoded_width, m.encoded_height, AV_PIX_FMT_RGB24, m.encoded_width, m.encoded_height,
                         pixel_format, SWS_BILINEAR | SWS_ACCURATE_RND | SWS_BITEXACT, nullptr, nullptr, nullptr);
  if (!m.sws) fail(ErrorCode::kUnsupported, kWriteStage, m.path, "cannot convert RGB to the encoder's pixel format");
  m.padded_storage.resize(static_cast<size_t>(m.encoded_width) * m.encoded_height * 3 + 64);
  m.padded = m.padded_storage.data() + (64 - reinterpret_cast<uintptr_t>(m.padded_storage.data()) % 64) % 64;
}

VideoWriter::~VideoWriter() = default;

int64_t VideoWriter::frames_written() const { return impl_->next_pts; }

void VideoWriter::write(const Image& rgb) {
  Impl& m = *impl_;
  if (m.closed) fail(ErrorCode::kInternal, kWriteStage, m.path, "write after close");
  if (rgb.width != m.width || rgb.height != m.height || rgb.channels != 3) {
    fail(ErrorCode::kBadValue, kWriteStage, m.path, "frame {} is {}x{}x{}, the video is {}x{}x3", m.next_pts, rgb.width,
         rgb.height, rgb.channels, m.width, m.height);
  }
  const int ew = m.encoded_width;
  for (int y = 0; y < m.encoded_height; ++y) {
    const uint8_t* src = rgb.at(0, std::min(y, m.height - 1));
    uint8_t* dst = m.padded + static_cast<size_t>(y) * ew * 3;
    std::memcpy(dst, src, static_cast<size_t>(m.width) * 3);
    for (int x = m.width; x < ew; ++x) std::memcpy(dst + x * 3, src + (m.width - 1) * 3, 3);
  }
  m.check(av_frame_make_writable(m.frame), "preparing a frame");
  const uint8_t* src[4] = {m.padded, nullptr, nullptr, nullptr};
  const int src_stride[4] = {3 * ew, 0, 0, 0};
  sws_scale(m.sws, src, src_stride, 0, m.encoded_height, m.frame->data, m.frame->linesize);
  m.frame->pts = m.next_pts++;
  m.drain(false);
}

void VideoWriter::close() {
  Impl& m = *impl_;
  if (m.closed) return;
  m.closed = true;
  if (m.next_pts == 0) fail(ErrorCode::kBadValue, kWriteStage, m.path, "no frames were written");
  m.drain(true);
  m.check(av_write_trailer(m.format), "writing the trailer");
  m.check(avio_closep(&m.format->pb), "closing the file");
  m.io_open = false;
  m.output->commit();
}

}  // namespace atu::io
