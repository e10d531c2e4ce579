/* helisim-example-controller: an outside controller written from docs/contract.md alone, in C against Cyclone DDS
 * and the IDL (helisim_msgs). It plays the controller role of `helisim run --without controller`:
 *
 *   1. join: read the dynamics' announcement (helisim/participant) for the run id, the contract version and the safe
 *      command; announce itself as the controller; refuse a run of another contract version;
 *   2. every frame: answer sensors(k) with actuators(k), stamped with the sample's stamp (the answer is the
 *      controller's frame_done: contract version 3 has no separate one); the frame answered last, when its sensors
 *      come again (the dynamics resends a slow lockstep frame), gets the same answer again;
 *   3. stop after answering the frame whose frame_clock says stopping, once the dynamics has left.
 *
 * Laws: `hold` (a PD hover hold on the sensor data around the safe command) or `replay FILE` (the command of each
 * frame from a file: "frame coll_mr b1 a1 coll_tr" per line, numbers as C's strtod reads them, exactly). `--hostile N`
 * replaces every Nth command with a bad one: NaN, +inf, -inf, +1.5 rad, -2 rad in turn, on each channel in turn.
 * `--drop-first N` ignores the first N sensor samples, as a subscriber whose connection was not yet made would miss
 * them (the dynamics' resend must then carry the run on).
 *
 * Usage: helisim-example-controller --domain D [--run-id R] [--law hold|replay] [--replay FILE] [--hostile N]
 *                                   [--drop-first N] [--join-timeout S] [--contract-version V] [--summary FILE]
 * Exit status: 0 the run completed, 2 bad options or a refused contract version, 3 a DDS failure, 4 the run ended
 * without its last frame.
 */
#include <dds/dds.h>
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "actuators.h"
#include "clock.h"
#include "contract.h"
#include "sensors.h"

/* The contract's QoS (docs/contract.md, "QoS"): reliable and transient local throughout; keep last `depth` (0: keep
 * all); the deadline (DDS_INFINITY: none). */
static dds_qos_t* qos(int32_t depth, dds_duration_t deadline) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(200));
  dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(q, depth > 0 ? DDS_HISTORY_KEEP_LAST : DDS_HISTORY_KEEP_ALL, depth > 0 ? depth : 0);
  dds_qset_deadline(q, deadline);
  return q;
}

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static dds_entity_t check(dds_entity_t e, const char* what) {
  if (e < 0) {
    fprintf(stderr, "helisim-example-controller: DDS: %s: %s\n", what, dds_strretcode(e));
    exit(3);
  }
  return e;
}

static void usage_error(const char* why) {
  fprintf(stderr, "helisim-example-controller: %s\n", why);
  exit(2);
}

/* The hold law: a PD hover hold around the safe command (the hover trim's controls) and the first sample's attitude
 * and position. Gains in rad of control per unit of error; signs from the R-50's control derivatives (a positive
 * collective climbs, a positive b1 pitches nose down, a positive a1 rolls right, a positive tail collective yaws
 * right). */
typedef struct {
  bool started;
  double euler0[3], position0[3];
} Hold;

static void hold_law(Hold* h, const double safe[4], const helisim_msg_SensorSample* s, double u[4]) {
  if (!h->started) {
    memcpy(h->euler0, s->euler_rad, sizeof h->euler0);
    memcpy(h->position0, s->gps_position_ned_m, sizeof h->position0);
    h->started = true;
  }
  const double psi = s->euler_rad[2], c = cos(psi), sn = sin(psi);
  const double* v = s->gps_velocity_ned_m_s;
  const double dn = s->gps_position_ned_m[0] - h->position0[0], de = s->gps_position_ned_m[1] - h->position0[1];
  /* Velocity and position errors along the heading (forward) and across it (right). */
  const double v_fwd = c * v[0] + sn * v[1], v_right = -sn * v[0] + c * v[1];
  const double x_fwd = c * dn + sn * de, x_right = -sn * dn + c * de;
  const double theta_ref = h->euler0[1] + 0.05 * v_fwd + 0.01 * x_fwd;
  const double phi_ref = h->euler0[0] - 0.05 * v_right - 0.01 * x_right;
  const double down_error = s->gps_position_ned_m[2] - h->position0[2];
  u[0] = safe[0] + 0.02 * down_error + 0.02 * v[2];
  u[1] = safe[1] + 0.5 * (s->euler_rad[1] - theta_ref) + 0.15 * s->gyro_rad_s[1];
  u[2] = safe[2] - 0.15 * (s->euler_rad[0] - phi_ref) - 0.04 * s->gyro_rad_s[0];
  u[3] = safe[3] - 0.1 * (psi - h->euler0[2]) - 0.03 * s->gyro_rad_s[2];
}

/* The replay law's commands, by frame. */
typedef struct {
  double (*u)[4];
  long count;
} Replay;

static Replay read_replay(const char* path) {
  Replay r = {NULL, 0};
  FILE* f = fopen(path, "r");
  if (!f) usage_error("--replay: the file cannot be read");
  long capacity = 0, frame;
  double u[4];
  int line = 0;
  char text[512];
  while (fgets(text, sizeof text, f)) {
    ++line;
    if (sscanf(text, "%ld %lf %lf %lf %lf", &frame, &u[0], &u[1], &u[2], &u[3]) != 5 || frame != r.count) {
      fprintf(stderr, "helisim-example-controller: %s:%d: expected 'frame coll_mr b1 a1 coll_tr', frames from 0\n",
              path, line);
      exit(2);
    }
    if (r.count == capacity) {
      capacity = capacity ? 2 * capacity : 1024;
      r.u = realloc(r.u, (size_t)capacity * sizeof *r.u);
      if (!r.u) usage_error("out of memory");
    }
    memcpy(r.u[r.count++], u, sizeof u);
  }
  fclose(f);
  return r;
}

int main(int argc, char** argv) {
  long domain = -1, hostile = 0, drop_first = 0;
  unsigned long long want_run_id = 0;
  const char *law = "hold", *replay_path = NULL, *summary_path = NULL;
  double join_timeout_s = 20.0;
  unsigned long contract_version = helisim_msg_CONTRACT_VERSION;
  static const struct option options[] = {{"domain", required_argument, 0, 'd'},
                                          {"run-id", required_argument, 0, 'r'},
                                          {"law", required_argument, 0, 'l'},
                                          {"replay", required_argument, 0, 'p'},
                                          {"hostile", required_argument, 0, 'h'},
                                          {"drop-first", required_argument, 0, 'f'},
                                          {"join-timeout", required_argument, 0, 'j'},
                                          {"contract-version", required_argument, 0, 'v'},
                                          {"summary", required_argument, 0, 's'},
                                          {0, 0, 0, 0}};
  for (int c; (c = getopt_long(argc, argv, "", options, NULL)) != -1;) {
    char* end = NULL;
    errno = 0;
    switch (c) {
      case 'd': domain = strtol(optarg, &end, 10); break;
      case 'r': want_run_id = strtoull(optarg, &end, 10); break;
      case 'l': law = optarg; break;
      case 'p': replay_path = optarg; break;
      case 'h': hostile = strtol(optarg, &end, 10); break;
      case 'f': drop_first = strtol(optarg, &end, 10); break;
      case 'j': join_timeout_s = strtod(optarg, &end); break;
      case 'v': contract_version = strtoul(optarg, &end, 10); break;
      case 's': summary_path = optarg; break;
      default: usage_error("unknown option (see the usage at the top of outside_controller.c)");
    }
    if (end && (*end != '\0' || errno)) usage_error("an option's value is not a number");
  }
  if (optind < argc) usage_error("unexpected argument");
  if (domain < 0 || domain > 230) usage_error("--domain: 0 to 230 (helisim run names its domain when it starts)");
  if (hostile < 0) usage_error("--hostile: N >= 1 (every Nth command bad), 0 for none");
  if (drop_first < 0) usage_error("--drop-first: N >= 0 sensor samples");
  if (!(join_timeout_s > 0.0)) usage_error("--join-timeout: seconds > 0");
  const bool replay_law = strcmp(law, "replay") == 0;
  if (!replay_law && strcmp(law, "hold") != 0) usage_error("--law: hold or replay");
  if (replay_law != (replay_path != NULL)) usage_error("--law replay needs --replay FILE, and --replay needs it");
  Replay replay = {NULL, 0};
  if (replay_law) replay = read_replay(replay_path);

  /* Topics, readers and writers with the contract's names, types and QoS. */
  const dds_entity_t p = check(dds_create_participant((dds_domainid_t)domain, NULL, NULL), "participant");
  dds_qos_t* stream = qos(1024, DDS_INFINITY);
  dds_qos_t* latest = qos(1, DDS_INFINITY);
  dds_qos_t* announce = qos(1, DDS_SECS(3600));
  dds_qos_t* announce_in = qos(0, DDS_INFINITY);
  const dds_entity_t t_participant = check(
      dds_create_topic(p, &helisim_msg_ParticipantAnnouncement_desc, "helisim/participant", announce_in, NULL), "topic");
  const dds_entity_t t_clock =
      check(dds_create_topic(p, &helisim_msg_FrameClock_desc, "helisim/frame_clock", latest, NULL), "topic");
  const dds_entity_t t_sensors =
      check(dds_create_topic(p, &helisim_msg_SensorSample_desc, "helisim/sensors", stream, NULL), "topic");
  const dds_entity_t t_actuators =
      check(dds_create_topic(p, &helisim_msg_ActuatorCommand_desc, "helisim/actuators", stream, NULL), "topic");
  const dds_entity_t announcements = check(dds_create_reader(p, t_participant, announce_in, NULL), "reader");
  const dds_entity_t clock_in = check(dds_create_reader(p, t_clock, latest, NULL), "reader");
  const dds_entity_t sensors_in = check(dds_create_reader(p, t_sensors, stream, NULL), "reader");
  const dds_entity_t announce_out = check(dds_create_writer(p, t_participant, announce, NULL), "writer");
  const dds_entity_t actuators_out = check(dds_create_writer(p, t_actuators, stream, NULL), "writer");
  dds_delete_qos(stream); /* the entities keep copies */
  dds_delete_qos(latest);
  dds_delete_qos(announce);
  dds_delete_qos(announce_in);

  /* 1. Join: the dynamics' announcement first. */
  helisim_msg_ParticipantAnnouncement run;
  bool found = false;
  for (const double until = now_s() + join_timeout_s; !found && now_s() < until;) {
    void* sample = &run;
    dds_sample_info_t info;
    while (!found && dds_take(announcements, &sample, &info, 1, 1) == 1)
      found = info.valid_data && run.service == helisim_msg_SERVICE_DYNAMICS &&
              (want_run_id == 0 || run.run_id == want_run_id);
    if (!found) dds_sleepfor(DDS_MSECS(10));
  }
  if (!found) {
    fprintf(stderr, "helisim-example-controller: no dynamics announced a run on domain %ld within %g s\n", domain,
            join_timeout_s);
    free(replay.u);
    dds_delete(p);
    return 4;
  }
  helisim_msg_ParticipantAnnouncement me;
  memset(&me, 0, sizeof me);
  me.service = helisim_msg_SERVICE_CONTROLLER;
  me.contract_version = (uint32_t)contract_version;
  me.run_id = run.run_id;
  me.pid = (int32_t)getpid();
  /* The join's time is the announcement's send time, taken before the write: the dynamics may read it, fly frame 0
     and the recorder take truth(0) before dds_write returns here (-0.25 ms once, on a loaded 2-core machine). */
  const double joined_wall_s = 1e-9 * (double)dds_time();
  check(dds_write(announce_out, &me), "write announcement");
  if (run.contract_version != contract_version) {
    fprintf(stderr, "helisim-example-controller: refused: the run implements contract version %u, this controller %lu\n",
            run.contract_version, contract_version);
    dds_sleepfor(DDS_SECS(1)); /* the dynamics reads the announcement, and refuses too */
    free(replay.u);
    dds_delete(p);
    return 2;
  }

  /* 2. Every frame: answer sensors(k). */
  const dds_entity_t waitset = check(dds_create_waitset(p), "waitset");
  check(dds_waitset_attach(waitset, check(dds_create_readcondition(sensors_in, DDS_ANY_STATE), "condition"), 0),
        "attach");
  Hold hold = {false, {0, 0, 0}, {0, 0, 0}};
  long long last_answered = -1, stop_frame = -1, first_frame = -1;
  unsigned long long answered = 0, answered_again = 0, dropped = 0, bad_sent[5] = {0, 0, 0, 0, 0}, replay_missing = 0;
  helisim_msg_ActuatorCommand a;  /* the last answer, sent again when its frame comes again */
  const double bad_values[5] = {NAN, INFINITY, -INFINITY, 1.5, -2.0};
  double last_activity = now_s();
  bool completed = false;
  double completed_at = -1.0;
  for (;;) {
    dds_waitset_wait(waitset, NULL, 0, DDS_MSECS(20));
    helisim_msg_SensorSample s;
    void* sample = &s;
    dds_sample_info_t info;
    while (dds_take(sensors_in, &sample, &info, 1, 1) == 1) {
      if (!info.valid_data || s.run_id != run.run_id) continue;
      if (dropped < (unsigned long long)drop_first) {
        ++dropped;
        continue;
      }
      if ((long long)s.stamp.frame == last_answered) { /* sent again: the same answer, not recomputed */
        check(dds_write(actuators_out, &a), "write actuators");
        ++answered_again;
        continue;
      }
      if ((long long)s.stamp.frame < last_answered) continue;
      double u[4];
      if (replay_law) {
        if ((long)s.stamp.frame < replay.count) {
          memcpy(u, replay.u[s.stamp.frame], sizeof u);
        } else {
          memcpy(u, run.safe_command_rad, sizeof u);
          ++replay_missing;
        }
      } else {
        hold_law(&hold, run.safe_command_rad, &s, u);
      }
      if (hostile > 0 && s.stamp.frame % (unsigned long long)hostile == (unsigned long long)(hostile - 1)) {
        const unsigned long long n = s.stamp.frame / (unsigned long long)hostile;
        u[n % 4] = bad_values[n % 5];
        ++bad_sent[n % 5];
      }
      memset(&a, 0, sizeof a);
      a.stamp = s.stamp; /* the frame answered, and its time */
      a.stamp.frame_id = helisim_msg_FRAME_NONE;
      a.coll_mr_rad = u[0];
      a.b1_rad = u[1];
      a.a1_rad = u[2];
      a.coll_tr_rad = u[3];
      a.source = replay_law ? helisim_msg_SOURCE_REPLAY : helisim_msg_SOURCE_CONTROLLER;
      a.run_id = run.run_id;
      check(dds_write(actuators_out, &a), "write actuators");
      if (first_frame < 0) first_frame = (long long)s.stamp.frame;
      last_answered = (long long)s.stamp.frame;
      ++answered;
      last_activity = now_s();
    }
    /* 3. Stop after the stopping frame; 1 s after a stopping clock whose frame does not come (a failed start-up);
     * 5 s without a frame (the dynamics is gone). */
    helisim_msg_FrameClock c;
    sample = &c;
    while (dds_take(clock_in, &sample, &info, 1, 1) == 1)
      if (info.valid_data && c.run_id == run.run_id && c.stopping) stop_frame = (long long)c.stamp.frame;
    completed = stop_frame >= 0 && last_answered >= stop_frame;
    /* Answered the last frame: stay, answering it again if it is resent, until the dynamics has left (the clock's
     * writer unmatched), at most 2 s (over shared memory an answer whose participant goes at once can be lost). */
    if (completed) {
      dds_subscription_matched_status_t m;
      if (completed_at < 0.0) completed_at = now_s();
      if (dds_get_subscription_matched_status(clock_in, &m) < 0 || m.current_count == 0 || now_s() - completed_at > 2.0)
        break;
      continue;
    }
    const double idle = now_s() - last_activity;
    if ((stop_frame >= 0 && idle > 1.0) || idle > (answered ? 5.0 : join_timeout_s + 5.0)) break;
  }
  if (summary_path) {
    FILE* f = fopen(summary_path, "w");
    if (f) {
      fprintf(f,
              "{\"service\": \"example-controller\", \"law\": \"%s\", \"run_id\": %llu, \"contract_version\": %lu, "
              "\"joined_wall_s\": %.6f, \"frames_done\": %llu, \"answered_again\": %llu, \"dropped\": %llu, \"first_frame\": %lld, \"last_frame\": %lld, "
              "\"completed\": %s, "
              "\"replay_missing\": %llu, \"bad_sent\": {\"nan\": %llu, \"plus_inf\": %llu, \"minus_inf\": %llu, "
              "\"plus_1_5_rad\": %llu, \"minus_2_rad\": %llu}}\n",
              law, (unsigned long long)run.run_id, contract_version, joined_wall_s, answered, answered_again, dropped, first_frame, last_answered,
              completed ? "true" : "false", replay_missing, bad_sent[0], bad_sent[1], bad_sent[2], bad_sent[3],
              bad_sent[4]);
      fclose(f);
    }
  }
  dds_sleepfor(DDS_MSECS(100)); /* the last samples reach their readers before the participant goes */
  free(replay.u);
  dds_delete(p);
  return completed ? 0 : 4;
}
