#include "atu/io/bvh.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <fmt/format.h>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/log.h"

namespace atu::io {
namespace {

constexpr const char* kStage = "bvh read";

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Whitespace-separated tokens with the line of each, for messages.
class Tokens {
 public:
  Tokens(const std::string& text, const std::string& source) : text_(text), source_(source) {}

  bool at_end() {
    skip_space();
    return pos_ >= text_.size();
  }
  std::string next(const char* what) {
    skip_space();
    if (pos_ >= text_.size()) fail(ErrorCode::kBadFormat, kStage, source_, "file ends where {} was expected (line {})", what, line_);
    const size_t start = pos_;
    while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
    return text_.substr(start, pos_ - start);
  }
  void expect(const char* keyword) {
    const std::string t = next(keyword);
    if (lower(t) != lower(keyword)) {
      fail(ErrorCode::kBadFormat, kStage, source_, "expected '{}' at line {}, found '{}'", keyword, line_, t);
    }
  }
  double number(const char* what) {
    const std::string t = next(what);
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end == t.c_str() || *end != '\0') {
      fail(ErrorCode::kBadFormat, kStage, source_, "expected a number for {} at line {}, found '{}'", what, line_, t);
    }
    return v;
  }
  int line() const { return line_; }
  const std::string& source() const { return source_; }
  // Fast path for the frame block: parses numbers in place.
  size_t position() const { return pos_; }
  void set_position(size_t p) { pos_ = p; }
  const std::string& text() const { return text_; }

 private:
  void skip_space() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  const std::string& text_;
  const std::string& source_;
  size_t pos_ = 0;
  int line_ = 1;
};

BvhChannel parse_channel(const std::string& token, Tokens& tokens) {
  const std::string t = lower(token);
  if (t == "xposition") return BvhChannel::kXposition;
  if (t == "yposition") return BvhChannel::kYposition;
  if (t == "zposition") return BvhChannel::kZposition;
  if (t == "xrotation") return BvhChannel::kXrotation;
  if (t == "yrotation") return BvhChannel::kYrotation;
  if (t == "zrotation") return BvhChannel::kZrotation;
  fail(ErrorCode::kBadFormat, kStage, tokens.source(),
       "unknown channel '{}' at line {} (Xposition..Zposition, Xrotation..Zrotation)", token, tokens.line());
}

const char* channel_name(BvhChannel c) {
  switch (c) {
    case BvhChannel::kXposition: return "Xposition";
    case BvhChannel::kYposition: return "Yposition";
    case BvhChannel::kZposition: return "Zposition";
    case BvhChannel::kXrotation: return "Xrotation";
    case BvhChannel::kYrotation: return "Yrotation";
    case BvhChannel::kZrotation: return "Zrotation";
  }
  return "";
}

Eigen::Vector3d read_offset(Tokens& tokens) {
  tokens.expect("OFFSET");
  Eigen::Vector3d o;
  for (int k = 0; k < 3; ++k) o[k] = tokens.number("an OFFSET component");
  if (!o.allFinite()) fail(ErrorCode::kBadFormat, kStage, tokens.source(), "non-finite OFFSET at line {}", tokens.line());
  return o;
}

// Parses "{ OFFSET ... CHANNELS ... (JOINT ... | End Site {...})* }" after a joint's name.
void parse_joint_body(Tokens& tokens, BvhMotion& motion, int index, int& channel_count, int depth) {
  if (depth > 256) fail(ErrorCode::kBadFormat, kStage, tokens.source(), "hierarchy nested deeper than 256 joints");
  tokens.expect("{");
  motion.joints[index].offset = read_offset(tokens);
  std::string t = tokens.next("CHANNELS, JOINT, End Site or }");
  if (lower(t) == "channels") {
    const double n = tokens.number("the channel count");
    if (n < 0 || n > 6 || n != std::floor(n)) {
      fail(ErrorCode::kBadFormat, kStage, tokens.source(), "channel count {} at line {} (0..6)", n, tokens.line());
    }
    motion.joints[index].first_channel = channel_count;
    for (int k = 0; k < static_cast<int>(n); ++k) {
      motion.joints[index].channels.push_back(parse_channel(tokens.next("a channel name"), tokens));
    }
    channel_count += static_cast<int>(n);
    t = tokens.next("JOINT, End Site or }");
  } else {
    motion.joints[index].first_channel = channel_count;
  }
  while (t != "}") {
    const std::string key = lower(t);
    if (key == "joint") {
      BvhJoint child;
      child.name = tokens.next("a joint name");
      child.parent = index;
      motion.joints.push_back(child);
      parse_joint_body(tokens, motion, static_cast<int>(motion.joints.size()) - 1, channel_count, depth + 1);
    } else if (key == "end") {
      tokens.expect("Site");
      tokens.expect("{");
      motion.joints[index].end_site = read_offset(tokens);
      tokens.expect("}");
    } else {
      fail(ErrorCode::kBadFormat, kStage, tokens.source(), "expected JOINT, End Site or '}}' at line {}, found '{}'",
           tokens.line(), t);
    }
    t = tokens.next("JOINT, End Site or }");
  }
}

Eigen::Matrix3d axis_rotation(BvhChannel c, double degrees) {
  const double r = degrees * M_PI / 180.0;
  const Eigen::Vector3d axis = c == BvhChannel::kXrotation   ? Eigen::Vector3d::UnitX()
                               : c == BvhChannel::kYrotation ? Eigen::Vector3d::UnitY()
                                                             : Eigen::Vector3d::UnitZ();
  return Eigen::AngleAxisd(r, axis).toRotationMatrix();
}

bool is_rotation(BvhChannel c) { return c >= BvhChannel::kXrotation; }

}  // namespace

int BvhMotion::joint_index(const std::string& name) const {
  for (size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].name == name) return static_cast<int>(j);
  }
  return -1;
}

BvhMotion parse_bvh(const std::string& text, const std::string& source) {
  Tokens tokens(text, source);
  BvhMotion motion;
  motion.source = source;
  tokens.expect("HIERARCHY");
  int channel_count = 0;
  std::string t = tokens.next("ROOT");
  if (lower(t) != "root") fail(ErrorCode::kBadFormat, kStage, source, "expected ROOT at line {}, found '{}'", tokens.line(), t);
  BvhJoint root;
  root.name = tokens.next("the root's name");
  motion.joints.push_back(root);
  parse_joint_body(tokens, motion, 0, channel_count, 0);
  t = tokens.next("MOTION");
  if (lower(t) == "root") fail(ErrorCode::kUnsupported, kStage, source, "several ROOT hierarchies (one skeleton expected)");
  if (lower(t) != "motion") fail(ErrorCode::kBadFormat, kStage, source, "expected MOTION at line {}, found '{}'", tokens.line(), t);
  tokens.expect("Frames:");
  const double frames = tokens.number("the frame count");
  if (frames != std::floor(frames) || frames < 0) fail(ErrorCode::kBadFormat, kStage, source, "frame count {} is not a count", frames);
  if (frames == 0) fail(ErrorCode::kBadFormat, kStage, source, "the file has zero frames");
  tokens.expect("Frame");
  tokens.expect("Time:");
  motion.frame_time = tokens.number("the frame time");
  if (!(motion.frame_time > 0) || !std::isfinite(motion.frame_time)) {
    fail(ErrorCode::kBadFormat, kStage, source, "frame time {} (a positive number of seconds expected)", motion.frame_time);
  }
  const int64_t num_frames = static_cast<int64_t>(frames);
  if (num_frames * std::max(channel_count, 1) > 200'000'000) {
    fail(ErrorCode::kBadFormat, kStage, source, "{} frames of {} channels is implausibly large", num_frames, channel_count);
  }
  motion.values.resize(num_frames, channel_count);
  // Frames are plain numbers; parse them in place (a 3000-frame file has ~200k values).
  const char* p = text.c_str() + tokens.position();
  const char* end_of_text = text.c_str() + text.size();
  for (int64_t f = 0; f < num_frames; ++f) {
    for (int c = 0; c < channel_count; ++c) {
      while (p < end_of_text && std::isspace(static_cast<unsigned char>(*p))) ++p;
      if (p >= end_of_text) {
        fail(ErrorCode::kBadFormat, kStage, source,
             "truncated: the header declares {} frames of {} channels, the file ends in frame {} ({} full frames)",
             num_frames, channel_count, f + 1, f);
      }
      char* next = nullptr;
      const double v = std::strtod(p, &next);
      if (next == p) {
        fail(ErrorCode::kBadFormat, kStage, source, "frame {} channel {}: '{}' is not a number", f + 1, c + 1,
             std::string(p, std::min<size_t>(16, end_of_text - p)));
      }
      if (!std::isfinite(v)) {
        int joint = 0;
        for (int j = 0; j < motion.num_joints(); ++j) {
          if (c >= motion.joints[j].first_channel) joint = j;
        }
        fail(ErrorCode::kBadValue, kStage, source, "frame {} channel {} (joint {}) is {}", f + 1, c + 1,
             motion.joints[joint].name, v);
      }
      motion.values(f, c) = v;
      p = next;
    }
  }
  while (p < end_of_text && std::isspace(static_cast<unsigned char>(*p))) ++p;
  if (p < end_of_text) {
    // Exporters often write one frame more than they declare (Boxing_Toes.bvh does); keep
    // the declared ones, as other readers do, and say so.
    int64_t extra = 0;
    while (p < end_of_text) {
      char* next = nullptr;
      std::strtod(p, &next);
      if (next == p) {
        fail(ErrorCode::kBadFormat, kStage, source, "text after the {} declared frames: '{}'", num_frames,
             std::string(p, std::min<size_t>(16, end_of_text - p)));
      }
      ++extra;
      p = next;
      while (p < end_of_text && std::isspace(static_cast<unsigned char>(*p))) ++p;
    }
    spdlog::warn("{}: {} values ({:.2f} frames) after the {} frames the header declares; ignored", source, extra,
                 double(extra) / channel_count, num_frames);
  }
  return motion;
}

BvhMotion read_bvh(const std::filesystem::path& path) {
  return parse_bvh(read_file(path, kStage), path.string());
}

std::string format_bvh(const BvhMotion& motion) {
  std::string out = "HIERARCHY\n";
  std::vector<std::vector<int>> children(motion.joints.size());
  for (int j = 1; j < motion.num_joints(); ++j) children[motion.joints[j].parent].push_back(j);
  // Channel columns follow the depth-first order of the text, whatever the joints' order in
  // memory (a body model's joints are breadth-first).
  std::vector<int> text_order;
  std::function<void(int, int)> write_joint = [&](int j, int depth) {
    text_order.push_back(j);
    const std::string indent(depth, '\t');
    const BvhJoint& joint = motion.joints[j];
    out += indent + (j == 0 ? "ROOT " : "JOINT ") + joint.name + "\n" + indent + "{\n";
    out += fmt::format("{}\tOFFSET {:.6f} {:.6f} {:.6f}\n", indent, joint.offset.x(), joint.offset.y(), joint.offset.z());
    if (!joint.channels.empty()) {
      out += fmt::format("{}\tCHANNELS {}", indent, joint.channels.size());
      for (BvhChannel c : joint.channels) out += std::string(" ") + channel_name(c);
      out += "\n";
    }
    for (int c : children[j]) write_joint(c, depth + 1);
    if (joint.end_site) {
      out += indent + "\tEnd Site\n" + indent + "\t{\n";
      out += fmt::format("{}\t\tOFFSET {:.6f} {:.6f} {:.6f}\n", indent, joint.end_site->x(), joint.end_site->y(),
                         joint.end_site->z());
      out += indent + "\t}\n";
    }
    out += indent + "}\n";
  };
  write_joint(0, 0);
  out += fmt::format("MOTION\nFrames: {}\nFrame Time: {:.8f}\n", motion.num_frames(), motion.frame_time);
  for (int f = 0; f < motion.num_frames(); ++f) {
    bool first = true;
    for (int j : text_order) {
      const BvhJoint& joint = motion.joints[j];
      for (size_t k = 0; k < joint.channels.size(); ++k) {
        out += fmt::format(first ? "{:.6f}" : " {:.6f}", motion.values(f, joint.first_channel + static_cast<int>(k)));
        first = false;
      }
    }
    out += "\n";
  }
  return out;
}

void write_bvh(const std::filesystem::path& path, const BvhMotion& motion) {
  write_file_atomic(path, format_bvh(motion), "bvh write");
}

Eigen::Matrix3d bvh_local_rotation(const BvhJoint& joint, const double* frame_values) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  for (size_t k = 0; k < joint.channels.size(); ++k) {
    if (is_rotation(joint.channels[k])) r = r * axis_rotation(joint.channels[k], frame_values[joint.first_channel + k]);
  }
  return r;
}

BvhPose bvh_pose(const BvhMotion& motion, int frame) {
  const int n = motion.num_joints();
  BvhPose pose;
  pose.local_rotation.resize(n);
  pose.world_rotation.resize(n);
  pose.world_position.resize(n);
  Eigen::VectorXd zero = Eigen::VectorXd::Zero(std::max(motion.num_channels(), 1));
  Eigen::VectorXd row = frame >= 0 ? Eigen::VectorXd(motion.values.row(frame).transpose()) : zero;
  for (int j = 0; j < n; ++j) {
    const BvhJoint& joint = motion.joints[j];
    Eigen::Vector3d translation = joint.offset;
    for (size_t k = 0; k < joint.channels.size(); ++k) {
      const double v = row[joint.first_channel + k];
      switch (joint.channels[k]) {
        case BvhChannel::kXposition: translation.x() += v; break;
        case BvhChannel::kYposition: translation.y() += v; break;
        case BvhChannel::kZposition: translation.z() += v; break;
        default: break;
      }
    }
    pose.local_rotation[j] = bvh_local_rotation(joint, row.data());
    if (joint.parent < 0) {
      pose.world_rotation[j] = pose.local_rotation[j];
      pose.world_position[j] = translation;
    } else {
      pose.world_rotation[j] = pose.world_rotation[joint.parent] * pose.local_rotation[j];
      pose.world_position[j] = pose.world_position[joint.parent] + pose.world_rotation[joint.parent] * translation;
    }
  }
  return pose;
}

Eigen::Vector3d bvh_euler_angles(const BvhJoint& joint, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& previous) {
  int axes[3];
  int n = 0;
  for (BvhChannel c : joint.channels) {
    if (is_rotation(c) && n < 3) axes[n++] = static_cast<int>(c) - static_cast<int>(BvhChannel::kXrotation);
  }
  if (n != 3 || axes[0] == axes[1] || axes[1] == axes[2] || axes[0] == axes[2]) {
    fail(ErrorCode::kUnsupported, "bvh write", "", "joint {} needs three distinct rotation channels", joint.name);
  }
  const Eigen::Vector3d first = rotation.eulerAngles(axes[0], axes[1], axes[2]);
  // Tait-Bryan angles have a second solution (a + pi, pi - b, c + pi).
  const Eigen::Vector3d second(first[0] + M_PI, M_PI - first[1], first[2] + M_PI);
  const Eigen::Vector3d prev = previous * M_PI / 180.0;
  auto nearest = [&](Eigen::Vector3d a) {
    for (int k = 0; k < 3; ++k) a[k] += 2 * M_PI * std::round((prev[k] - a[k]) / (2 * M_PI));
    return a;
  };
  const auto compose = [&](const Eigen::Vector3d& angles) {
    Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
    for (int k = 0; k < 3; ++k) m = m * Eigen::AngleAxisd(angles[k], Eigen::Vector3d::Unit(axes[k])).toRotationMatrix();
    return m;
  };
  const Eigen::Vector3d a = nearest(first), b = nearest(second);
  // The twin holds for every Tait-Bryan order up to signs; keep it only where it reproduces.
  const bool twin_valid = (compose(b) - rotation).norm() < 1e-6;
  const Eigen::Vector3d best = !twin_valid || (a - prev).squaredNorm() <= (b - prev).squaredNorm() ? a : b;
  return best * 180.0 / M_PI;
}

}  // namespace atu::io
