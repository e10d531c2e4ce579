/* helisim-hostile: a hostile controller for tests/runtime/hostile_test.py. It joins a run of `helisim run --without
 * controller` as docs/contract.md says, and answers frame k by the kind k % 10:
 *
 *   0 valid          the safe command + 1e-3 rad on every channel, stamped k
 *   1 nan            NaN on channel (k / 10) % 4
 *   2 inf            +inf or -inf (alternating) on that channel
 *   3 out_of_range   +1.5 or -2 rad on that channel
 *   4 future_frame   a valid command stamped k + 500
 *   5 past_frame     a valid command stamped k - 3
 *   6 bad_frame_id   stamped k with frame_id FRAME_NED
 *   7 bad_time       stamped k with sim_time_s one second off
 *   8 flood          the valid command, then 99 more for frame k with other values, one every 100 us (10 kHz); in
 *                    real time from a thread, while the next frames are answered (from the same writer, so each
 *                    arrives after the answer it repeats), in lockstep before reading the next frame
 *   9 malformed      two CDR payloads on helisim/actuators of the wrong size (the first 20 bytes; the sample with 64
 *                    bytes more), written with dds_writecdr, then the valid command
 *
 * The dynamics must refuse every command but kind 0's and 8's first (kind 9's command follows a refused payload that
 * already answered its frame). Values 0.05 rad off the safe command mark in truth what a flown refusal would look like.
 * Summary (--summary): the answers sent by kind, the wrong-size payloads the C API wrote and refused, the frames
 * answered again (the resend rule).
 *
 * Usage: helisim-hostile --domain D [--summary FILE] [--join-timeout S]
 * Exit status: 0 the run completed, 2 bad options, 3 a DDS failure, 4 the run ended without its last frame.
 */
#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "actuators.h"
#include "clock.h"
#include "contract.h"
#include "sensors.h"

enum { KINDS = 10 };
static const char* const kind_names[KINDS] = {"valid",        "nan",      "inf",     "out_of_range", "future_frame",
                                              "past_frame",   "bad_frame_id", "bad_time", "flood",    "malformed"};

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
    fprintf(stderr, "helisim-hostile: DDS: %s: %s\n", what, dds_strretcode(e));
    exit(3);
  }
  return e;
}

static void usage_error(const char* why) {
  fprintf(stderr, "helisim-hostile: %s\n", why);
  exit(2);
}

/* The command of frame `frame`: the safe command shifted by `offset` on every channel. */
static helisim_msg_ActuatorCommand command(const helisim_msg_ParticipantAnnouncement* run, unsigned long long frame,
                                           double offset) {
  helisim_msg_ActuatorCommand a;
  memset(&a, 0, sizeof a);
  a.stamp.frame = frame;
  a.stamp.sim_time_s = (double)frame * run->dt_s;
  a.stamp.frame_id = helisim_msg_FRAME_NONE;
  a.coll_mr_rad = run->safe_command_rad[0] + offset;
  a.b1_rad = run->safe_command_rad[1] + offset;
  a.a1_rad = run->safe_command_rad[2] + offset;
  a.coll_tr_rad = run->safe_command_rad[3] + offset;
  a.source = helisim_msg_SOURCE_CONTROLLER;
  a.run_id = run->run_id;
  return a;
}

static double* channel(helisim_msg_ActuatorCommand* a, int i) {
  double* c[4] = {&a->coll_mr_rad, &a->b1_rad, &a->a1_rad, &a->coll_tr_rad};
  return c[i];
}

/* The flood of frame `frame`: 99 commands for it 0.05 rad off the safe command, one every 100 us. */
typedef struct {
  dds_entity_t writer;
  const helisim_msg_ParticipantAnnouncement* run;
  unsigned long long frame;
} Flood;

static void* flood(void* arg) {
  const Flood* f = arg;
  for (int i = 1; i < 100; ++i) {
    dds_sleepfor(DDS_USECS(100));
    helisim_msg_ActuatorCommand c = command(f->run, f->frame, 0.05);
    check(dds_write(f->writer, &c), "write actuators");
  }
  return NULL;
}

static void drain(dds_entity_t reader) {
  struct ddsi_serdata* own[64];
  dds_sample_info_t info[64];
  for (int n; (n = dds_takecdr(reader, own, 64, info, DDS_ANY_STATE)) > 0;)
    for (int i = 0; i < n; ++i) ddsi_serdata_unref(own[i]);
}

/* `a` as CDR (the encapsulation header and the body) in `cdr`, and its sertype; NULL when it did not come back
 * within a second. The C API of Cyclone 0.10 reaches a topic's sertype only through a sample: `a` is written with
 * the run id `decoy` (which every participant of the run ignores), taken back from our own reader, and the run id
 * `run_id` put in its place. */
static const struct ddsi_sertype* as_cdr(dds_entity_t writer, dds_entity_t own_reader, helisim_msg_ActuatorCommand a,
                                         unsigned long long run_id, unsigned long long decoy, unsigned char* cdr,
                                         size_t capacity, size_t* cdr_size) {
  drain(own_reader);
  a.run_id = decoy;
  check(dds_write(writer, &a), "write actuators");
  for (const double until = now_s() + 1.0; now_s() < until;) {
    struct ddsi_serdata* d = NULL;
    dds_sample_info_t info;
    if (dds_takecdr(own_reader, &d, 1, &info, DDS_ANY_STATE) != 1) {
      dds_sleepfor(DDS_MSECS(1));
      continue;
    }
    const struct ddsi_sertype* type = d->type;
    *cdr_size = ddsi_serdata_size(d);
    if (*cdr_size > capacity) *cdr_size = capacity;
    ddsi_serdata_to_ser(d, 0, *cdr_size, cdr);
    ddsi_serdata_unref(d);
    for (size_t i = 0; i + sizeof decoy <= *cdr_size; ++i) /* else another of ours (the flood's): take the next */
      if (memcmp(cdr + i, &decoy, sizeof decoy) == 0) {
        memcpy(cdr + i, &run_id, sizeof run_id);
        return type;
      }
  }
  return NULL;
}

int main(int argc, char** argv) {
  long domain = -1;
  const char* summary_path = NULL;
  double join_timeout_s = 20.0;
  static const struct option options[] = {{"domain", required_argument, 0, 'd'},
                                          {"summary", required_argument, 0, 's'},
                                          {"join-timeout", required_argument, 0, 'j'},
                                          {0, 0, 0, 0}};
  for (int c; (c = getopt_long(argc, argv, "", options, NULL)) != -1;) {
    char* end = NULL;
    errno = 0;
    switch (c) {
      case 'd': domain = strtol(optarg, &end, 10); break;
      case 's': summary_path = optarg; break;
      case 'j': join_timeout_s = strtod(optarg, &end); break;
      default: usage_error("unknown option (see the usage at the top of hostile_participant.c)");
    }
    if (end && (*end != '\0' || errno)) usage_error("an option's value is not a number");
  }
  if (optind < argc) usage_error("unexpected argument");
  if (domain < 0 || domain > 230) usage_error("--domain: 0 to 230");
  if (!(join_timeout_s > 0.0)) usage_error("--join-timeout: seconds > 0");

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
  const dds_entity_t own_actuators = check(dds_create_reader(p, t_actuators, stream, NULL), "reader");
  const dds_entity_t announce_out = check(dds_create_writer(p, t_participant, announce, NULL), "writer");
  const dds_entity_t actuators_out = check(dds_create_writer(p, t_actuators, stream, NULL), "writer");
  dds_delete_qos(stream);
  dds_delete_qos(latest);
  dds_delete_qos(announce);
  dds_delete_qos(announce_in);

  helisim_msg_ParticipantAnnouncement run;
  bool found = false;
  for (const double until = now_s() + join_timeout_s; !found && now_s() < until;) {
    void* sample = &run;
    dds_sample_info_t info;
    while (!found && dds_take(announcements, &sample, &info, 1, 1) == 1)
      found = info.valid_data && run.service == helisim_msg_SERVICE_DYNAMICS;
    if (!found) dds_sleepfor(DDS_MSECS(10));
  }
  if (!found) {
    fprintf(stderr, "helisim-hostile: no dynamics announced a run on domain %ld\n", domain);
    dds_delete(p);
    return 4;
  }
  helisim_msg_ParticipantAnnouncement me;
  memset(&me, 0, sizeof me);
  me.service = helisim_msg_SERVICE_CONTROLLER;
  me.contract_version = helisim_msg_CONTRACT_VERSION;
  me.run_id = run.run_id;
  me.pid = (int32_t)getpid();
  check(dds_write(announce_out, &me), "write announcement");

  const dds_entity_t waitset = check(dds_create_waitset(p), "waitset");
  check(dds_waitset_attach(waitset, check(dds_create_readcondition(sensors_in, DDS_ANY_STATE), "condition"), 0),
        "attach");
  long long last_answered = -1, stop_frame = -1;
  unsigned long long sent[KINDS] = {0}, malformed_written = 0, malformed_refused_by_api = 0, answered_again = 0;
  unsigned char cdr[512];
  size_t cdr_size = 0;
  helisim_msg_ActuatorCommand last; /* the last answer, sent again when its frame comes again */
  double last_activity = now_s();
  bool completed = false, flooding = false;
  pthread_t flooder;
  Flood flood_args;
  for (;;) {
    dds_waitset_wait(waitset, NULL, 0, DDS_MSECS(20));
    helisim_msg_SensorSample s;
    void* sample = &s;
    dds_sample_info_t info;
    while (dds_take(sensors_in, &sample, &info, 1, 1) == 1) {
      if (!info.valid_data || s.run_id != run.run_id) continue;
      const long long k = (long long)s.stamp.frame;
      if (k < last_answered) continue;
      if (k == last_answered) { /* the resend rule: the same answer again */
        check(dds_write(actuators_out, &last), "write actuators");
        ++answered_again;
        continue;
      }
      const int kind = (int)(k % KINDS);
      const int ch = (int)((k / KINDS) % 4);
      const bool odd = (k / KINDS) % 2 == 1;
      helisim_msg_ActuatorCommand a = command(&run, (unsigned long long)k, 1e-3);
      switch (kind) {
        case 1: *channel(&a, ch) = NAN; break;
        case 2: *channel(&a, ch) = odd ? -INFINITY : INFINITY; break;
        case 3: *channel(&a, ch) = odd ? -2.0 : 1.5; break;
        case 4: a = command(&run, (unsigned long long)k + 500, 0.05); break;
        case 5: a = command(&run, (unsigned long long)(k >= 3 ? k - 3 : 0), 0.05); break;
        case 6: a.stamp.frame_id = helisim_msg_FRAME_NED; break;
        case 7: a.stamp.sim_time_s += 1.0; break;
        default: break;
      }
      if (kind == 9) {
        /* Wrong sizes, as a writer of another struct under this topic's type name would send them: the command
         * (0.05 rad off the safe one) cut to 20 bytes, and with 64 bytes more. */
        const struct ddsi_sertype* sertype = as_cdr(actuators_out, own_actuators, command(&run, (unsigned long long)k, 0.05),
                                                    run.run_id, run.run_id ^ 1ULL, cdr, sizeof cdr - 64, &cdr_size);
        if (!sertype) {
          fprintf(stderr, "helisim-hostile: frame %lld: no serialized command to spoil\n", k);
          ++malformed_refused_by_api;
        } else {
          const size_t sizes[2] = {20, cdr_size + 64};
          memset(cdr + cdr_size, 0x7f, 64);
          for (int i = 0; i < 2; ++i) {
            ddsrt_iovec_t iov = {.iov_base = cdr, .iov_len = (ddsrt_iov_len_t)sizes[i]};
            struct ddsi_serdata* sd = ddsi_serdata_from_ser_iov(sertype, SDK_DATA, 1, &iov, sizes[i]);
            if (!sd) {
              ++malformed_refused_by_api;
              continue;
            }
            sd->timestamp.v = dds_time();
            if (dds_writecdr(actuators_out, sd) == DDS_RETCODE_OK)
              ++malformed_written;
            else
              ++malformed_refused_by_api;
          }
        }
      }
      check(dds_write(actuators_out, &a), "write actuators");
      last = a;
      ++sent[kind];
      if (kind == 8) {
        if (flooding) pthread_join(flooder, NULL);
        flood_args = (Flood){actuators_out, &run, (unsigned long long)k};
        flooding = pthread_create(&flooder, NULL, flood, &flood_args) == 0;
        if (!flooding) {
          fprintf(stderr, "helisim-hostile: no thread for the flood\n");
          exit(4);
        }
        if (run.mode == helisim_msg_MODE_LOCKSTEP) {
          pthread_join(flooder, NULL);
          flooding = false;
        }
      }
      last_answered = k;
      last_activity = now_s();
    }
    drain(own_actuators); /* our own commands come back to this reader */
    helisim_msg_FrameClock c;
    sample = &c;
    while (dds_take(clock_in, &sample, &info, 1, 1) == 1)
      if (info.valid_data && c.run_id == run.run_id && c.stopping) stop_frame = (long long)c.stamp.frame;
    completed = stop_frame >= 0 && last_answered >= stop_frame;
    const double idle = now_s() - last_activity;
    if (completed || (stop_frame >= 0 && idle > 1.0) || idle > (last_answered >= 0 ? 5.0 : join_timeout_s + 5.0))
      break;
  }
  if (flooding) pthread_join(flooder, NULL);
  if (summary_path) {
    FILE* f = fopen(summary_path, "w");
    if (f) {
      fprintf(f, "{\"last_frame\": %lld, \"completed\": %s, \"malformed_written\": %llu, "
                 "\"malformed_refused_by_api\": %llu, \"answered_again\": %llu, \"cdr_size\": %zu, \"sent\": {",
              last_answered, completed ? "true" : "false", malformed_written, malformed_refused_by_api, answered_again,
              cdr_size);
      for (int i = 0; i < KINDS; ++i) fprintf(f, "%s\"%s\": %llu", i ? ", " : "", kind_names[i], sent[i]);
      fprintf(f, "}}\n");
      fclose(f);
    }
  }
  dds_sleepfor(DDS_MSECS(100));
  dds_delete(p);
  return completed ? 0 : 4;
}
