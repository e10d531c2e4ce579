#pragma once
/// @file frame_account.hpp
/// The dynamics' account of each role's answers, frame by frame, and the rule that picks the command a frame flies
/// (docs/contract.md, "Frames"). No DDS: the dynamics feeds in what it takes from its readers.
///
/// Frame k: the dynamics publishes truth(k); every role answers it; the controller's answer is actuators(k). The
/// command flown over [t_k, t_k+1) is, in lockstep, actuators(k) when it is valid and else the safe command (also when
/// the role's only answer was refused for its stamp); in real time the newest valid command no more than
/// `stale_frames` frames old, else the safe command.
#include <array>
#include <cmath>

namespace helisim::realtime {

/// Lockstep: an observer (the recorder) acknowledges with frame_done at least every this many frames, and the last
/// frame (docs/contract.md, "Frames"); a frame starts while its newest acknowledgement is at most the observer lag
/// behind, which must therefore be at least this.
inline constexpr int kObserverAckFrames = 8;

/// Why a command was refused (docs/contract.md, "Bad and late samples").
enum class Refusal {
  none,          ///< not refused
  not_finite,    ///< a value NaN or infinite
  out_of_range,  ///< a value beyond the model's limit (+-1 rad)
  bad_stamp,     ///< frame_id not FRAME_NONE, or sim_time_s not frame * dt (within half a period)
  future_frame,  ///< stamped with a frame the dynamics has not yet published
  past_frame,    ///< stamped with a frame older than the role's newest answer
  wrong_size,    ///< its serialized form is not the size of the type's (a payload of another struct)
};

/// Refused commands by kind.
struct RefusalCounts {
  unsigned long long not_finite = 0, out_of_range = 0, bad_stamp = 0, future_frame = 0, past_frame = 0, wrong_size = 0;
  void add(Refusal r) {
    switch (r) {
      case Refusal::not_finite: ++not_finite; break;
      case Refusal::out_of_range: ++out_of_range; break;
      case Refusal::bad_stamp: ++bad_stamp; break;
      case Refusal::future_frame: ++future_frame; break;
      case Refusal::past_frame: ++past_frame; break;
      case Refusal::wrong_size: ++wrong_size; break;
      case Refusal::none: break;
    }
  }
};

/// Whether a sample's stamp is that of frame `frame`: `sim_time_s` within half a period of frame * dt.
inline bool stamp_time_matches(unsigned long long frame, double sim_time_s, double dt_s) {
  return std::abs(sim_time_s - static_cast<double>(frame) * dt_s) <= 0.5 * dt_s;
}

/// One role's answers as the dynamics counted them.
struct RoleCounts {
  unsigned long long answered = 0;  ///< frames answered, each once
  unsigned long long late = 0;      ///< of those, answered after the dynamics needed the answer (real time)
  unsigned long long rejected = 0;  ///< samples refused: a command not finite or out of range, a frame not yet published
  unsigned long long repeated = 0;  ///< answers to a frame already answered (ignored)
  unsigned long long stale = 0;     ///< frames flown on an older command of the role (real time)
  unsigned long long safe = 0;      ///< frames flown on the safe command for want of a valid command of the role
};

/// A role's frame completions (its answer sample, or frame_done).
class Completions {
 public:
  /// frame_done(`frame`), taken while the dynamics is at frame `current`; `late`: written more than a frame period
  /// after truth(frame) was published. A frame beyond `current` is refused, one already finished is a repeat.
  void receive(unsigned long long frame, long long current, bool late) {
    if (!advance(frame, current)) return;
    ++counts_.answered;
    counts_.late += late ? 1 : 0;
  }
  /// An observer's acknowledgement (docs/contract.md, "Frames"): frame_done(`frame`) finishes every frame up to
  /// `frame`, so each frame it newly covers counts as answered once. Refused and repeated as receive().
  void receive_through(unsigned long long frame, long long current) {
    const long long before = newest_;
    if (advance(frame, current)) counts_.answered += static_cast<unsigned long long>(newest_ - before);
  }
  /// Whether the role has finished frame `k`, or a frame at most `lag` before it.
  bool finished(long long k, long long lag = 0) const { return newest_ >= 0 && newest_ + lag >= k; }
  long long newest() const { return newest_; }
  const RoleCounts& counts() const { return counts_; }

 private:
  /// Counts a frame beyond `current` as refused and one already finished as a repeat; otherwise makes it the
  /// newest and returns true.
  bool advance(unsigned long long frame, long long current) {
    const auto f = static_cast<long long>(frame);
    if (f > current) {
      ++counts_.rejected;
      return false;
    }
    if (f <= newest_) {
      ++counts_.repeated;
      return false;
    }
    newest_ = f;
    return true;
  }

  long long newest_ = -1;
  RoleCounts counts_;
};

/// The controller's commands as the dynamics receives them, and the command each frame flies.
class Commands {
 public:
  struct Command {
    long long frame = -1;          ///< the frame whose sensors it answers; -1: none
    std::array<double, 4> u{};     ///< coll_mr, b1, a1, coll_tr [rad]
  };
  enum class Flown { current, older, safe };
  struct Choice {
    Flown flown;
    Command command;  ///< the command flown; for Flown::safe, frame -1 and the safe command
  };

  /// `lockstep`: a refusal not stamped with an answerable frame answers the frame the dynamics is at (it waits for
  /// that frame's answer); in real time nothing waits for it, and it answers no frame.
  explicit Commands(const std::array<double, 4>& safe, bool lockstep = true) : safe_(safe), lockstep_(lockstep) {}

  /// A command taken while the dynamics is at frame `current`; `refusal`: what is wrong with its values or stamp
  /// (Refusal::none: finite, within the limits, stamped as its frame). The first answer to a frame counts, a second
  /// one (the resend rule) is a repeat. An answer taken after its frame's wait (its frame is older than `current`) is
  /// late. A command stamped beyond `current`, or older than the newest answer, is refused (future_frame,
  /// past_frame); in lockstep it is the role's answer to `current` when that frame has none yet, so a frame whose
  /// only command was refused flies the safe command instead of waiting for the frame timeout.
  void receive(const Command& c, Refusal refusal, long long current) {
    if (c.frame == newest_answer_) {
      ++counts_.repeated;
      return;
    }
    if (c.frame > current || c.frame < newest_answer_) {
      refuse_for(current, c.frame > current ? Refusal::future_frame : Refusal::past_frame);
      return;
    }
    newest_answer_ = c.frame;
    ++counts_.answered;
    counts_.late += c.frame < current ? 1 : 0;
    if (refusal != Refusal::none) {
      refuse(refusal);
      return;
    }
    newest_valid_ = c;
  }
  /// A sample whose payload was not of the type's size, taken at frame `current`: refused whatever its leading bytes
  /// say; in lockstep the role's answer to `current` when that frame has none yet.
  void refuse_malformed(long long current) { refuse_for(current, Refusal::wrong_size); }
  /// Whether an answer to frame `k` is in, valid or refused.
  bool answered(long long k) const { return newest_answer_ == k; }

  /// The command to fly over [t_k, t_k+1): actuators(k) when valid; else in real time the newest valid command at most
  /// `stale_frames` old; else the safe command. Counts the frames flown on an older or the safe command.
  Choice choose(long long k, bool lockstep, long long stale_frames) {
    if (newest_valid_.frame == k) return {Flown::current, newest_valid_};
    if (!lockstep && newest_valid_.frame >= 0 && newest_valid_.frame >= k - stale_frames) {
      ++counts_.stale;
      return {Flown::older, newest_valid_};
    }
    ++counts_.safe;
    return {Flown::safe, {-1, safe_}};
  }
  const RoleCounts& counts() const { return counts_; }
  const RefusalCounts& refusals() const { return refusals_; }

 private:
  void refuse(Refusal r) {
    ++counts_.rejected;
    refusals_.add(r);
  }
  /// A refusal not stamped with an answerable frame: in lockstep it answers `current` when that frame has none yet.
  void refuse_for(long long current, Refusal r) {
    refuse(r);
    if (lockstep_ && newest_answer_ < current) {
      newest_answer_ = current;
      ++counts_.answered;
    }
  }
  std::array<double, 4> safe_;
  bool lockstep_;
  long long newest_answer_ = -1;
  Command newest_valid_;
  RoleCounts counts_;
  RefusalCounts refusals_;
};

}  // namespace helisim::realtime
