#pragma once
/// @file frame_account.hpp
/// The dynamics' account of each role's answers, frame by frame, and the rule that picks the command a frame flies
/// (docs/contract.md, "Frames"). No DDS: the dynamics feeds in what it takes from its readers.
///
/// Frame k: the dynamics publishes truth(k); every role answers it; the controller's answer is actuators(k). The
/// command flown over [t_k, t_k+1) is, in lockstep, actuators(k) when it is valid and else the safe command; in real
/// time the newest valid command no more than `stale_frames` frames old, else the safe command.
#include <array>

namespace helisim::realtime {

/// One role's answers as the dynamics counted them.
struct RoleCounts {
  unsigned long long answered = 0;  ///< frames answered, each once
  unsigned long long late = 0;      ///< of those, answered after the dynamics needed the answer (real time)
  unsigned long long rejected = 0;  ///< samples refused: a command not finite or out of range, a frame not yet published
  unsigned long long repeated = 0;  ///< answers to a frame already answered (ignored)
  unsigned long long stale = 0;     ///< frames flown on an older command of the role (real time)
  unsigned long long safe = 0;      ///< frames flown on the safe command for want of a valid command of the role
};

/// A role's frame completions (frame_done).
class Completions {
 public:
  /// frame_done(`frame`), taken while the dynamics is at frame `current`; `late`: written more than a frame period
  /// after truth(frame) was published. A frame beyond `current` is refused, one already finished is a repeat.
  void receive(unsigned long long frame, long long current, bool late) {
    const auto f = static_cast<long long>(frame);
    if (f > current) {
      ++counts_.rejected;
    } else if (f <= newest_) {
      ++counts_.repeated;
    } else {
      newest_ = f;
      ++counts_.answered;
      counts_.late += late ? 1 : 0;
    }
  }
  /// Whether the role has finished frame `k`, or a frame at most `lag` before it.
  bool finished(long long k, long long lag = 0) const { return newest_ >= 0 && newest_ + lag >= k; }
  long long newest() const { return newest_; }
  const RoleCounts& counts() const { return counts_; }

 private:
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

  explicit Commands(const std::array<double, 4>& safe) : safe_(safe) {}

  /// A command taken while the dynamics is at frame `current`; `valid`: finite and within the limits. An answer to a
  /// frame beyond `current` is refused; the first answer to a frame counts, later ones are repeats. An answer taken
  /// after its frame's wait (its frame is older than `current`) is late.
  void receive(const Command& c, bool valid, long long current) {
    if (c.frame > current) {
      ++counts_.rejected;
      return;
    }
    if (c.frame <= newest_answer_) {
      ++counts_.repeated;
      return;
    }
    newest_answer_ = c.frame;
    ++counts_.answered;
    counts_.late += c.frame < current ? 1 : 0;
    if (!valid) {
      ++counts_.rejected;
      return;
    }
    newest_valid_ = c;
  }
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

 private:
  std::array<double, 4> safe_;
  long long newest_answer_ = -1;
  Command newest_valid_;
  RoleCounts counts_;
};

}  // namespace helisim::realtime
