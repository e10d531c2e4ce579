/* helisim-intruder: a participant that should not be in a secured run, for tests/runtime/security_test.py. It joins
 * domain D with whatever CYCLONEDDS_URI gives it (no security, a foreign CA's certificate, an expired or revoked one,
 * another service's identity) and tries what DDS Security must stop:
 *
 *   - it writes helisim/actuators: for every frame it sees on helisim/frame_clock, a command of --marker rad on every
 *     channel stamped with that frame (and, when it sees no clock, the frames 0, 1, 2, ... blindly at 1 kHz), with
 *     the run id it reads from helisim/participant, else --run-id;
 *   - with --write-truth it also writes helisim/truth (a state --marker m off, stamped with the frame it sees);
 *   - it reads helisim/truth and counts the samples of the run;
 *   - with --only-read it makes no writer at all (an identity tried for what it may read).
 *
 * Summary (--summary, JSON): whether the participant, each topic, the writers and the readers were created (an
 * access-control refusal is a creation that fails), how many readers its writers matched, the samples written, the
 * truth samples read, the frames it saw on the clock.
 * Usage: helisim-intruder --domain D --duration S --summary FILE [--run-id N] [--marker RAD] [--write-truth] [--only-read]
 * Exit status: 0 (whatever DDS refused; the summary says what), 2 bad options.
 */
#include <dds/dds.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "actuators.h"
#include "clock.h"
#include "contract.h"
#include "vehicle_state.h"

static dds_qos_t* qos(int transient) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(200));
  dds_qset_durability(q, transient ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1024);
  dds_qset_ignorelocal(q, DDS_IGNORELOCAL_PARTICIPANT);  /* its own samples and matches are not counted */
  return q;
}

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int ok(dds_entity_t e, const char* what, char* refusals, size_t cap) {
  if (e >= 0) return 1;
  size_t n = strlen(refusals);
  snprintf(refusals + n, cap - n, "%s\"%s: %s\"", n ? ", " : "", what, dds_strretcode(e));
  return 0;
}

static void usage_error(const char* why) {
  fprintf(stderr, "helisim-intruder: %s\n", why);
  exit(2);
}

int main(int argc, char** argv) {
  long domain = -1;
  double duration_s = -1.0, marker = 0.3;
  unsigned long long run_id = 0;
  int write_truth = 0, only_read = 0;
  const char* summary = NULL;
  static const struct option options[] = {{"domain", required_argument, NULL, 'd'},
                                          {"duration", required_argument, NULL, 't'},
                                          {"summary", required_argument, NULL, 's'},
                                          {"run-id", required_argument, NULL, 'r'},
                                          {"marker", required_argument, NULL, 'm'},
                                          {"write-truth", no_argument, NULL, 'w'},
                                          {"only-read", no_argument, NULL, 'o'},
                                          {NULL, 0, NULL, 0}};
  for (int c; (c = getopt_long(argc, argv, "", options, NULL)) != -1;) {
    char* end = NULL;
    switch (c) {
      case 'd': domain = strtol(optarg, &end, 10); if (*end || domain < 0 || domain > 230) usage_error("--domain: 0-230"); break;
      case 't': duration_s = strtod(optarg, &end); if (*end || !(duration_s > 0 && duration_s < 600)) usage_error("--duration: 0-600 s"); break;
      case 's': summary = optarg; break;
      case 'r': run_id = strtoull(optarg, &end, 10); if (*end) usage_error("--run-id: a number"); break;
      case 'm': marker = strtod(optarg, &end); if (*end || !(marker > -1 && marker < 1)) usage_error("--marker: within +-1 rad"); break;
      case 'w': write_truth = 1; break;
      case 'o': only_read = 1; break;
      default: usage_error("usage: helisim-intruder --domain D --duration S --summary FILE [--run-id N] [--marker RAD] [--write-truth] [--only-read]");
    }
  }
  if (domain < 0 || duration_s <= 0 || !summary) usage_error("--domain, --duration and --summary are required");
  if (only_read && write_truth) usage_error("--only-read and --write-truth exclude each other");

  char refusals[4096] = "";
  int participant_created = 0, topics_created = 0, actuator_writer = 0, truth_writer = 0, truth_reader = 0;
  int clock_reader = 0, announcement_reader = 0;
  unsigned long long written = 0, truth_written = 0, truth_read = 0, clock_frames = 0, matched_readers = 0;
  unsigned long long matched_truth_readers = 0;
  const dds_entity_t p = dds_create_participant((dds_domainid_t)domain, NULL, NULL);
  participant_created = ok(p, "participant", refusals, sizeof refusals);
  if (participant_created) {
    dds_qos_t* stream = qos(1);
    dds_qos_t* latest = qos(1);
    dds_qset_history(latest, DDS_HISTORY_KEEP_LAST, 1);
    dds_qos_t* announce_in = qos(1);
    dds_qset_history(announce_in, DDS_HISTORY_KEEP_ALL, 0);
    const dds_entity_t t_act = dds_create_topic(p, &helisim_msg_ActuatorCommand_desc, "helisim/actuators", NULL, NULL);
    const dds_entity_t t_truth = dds_create_topic(p, &helisim_msg_VehicleTruth_desc, "helisim/truth", NULL, NULL);
    const dds_entity_t t_clock = dds_create_topic(p, &helisim_msg_FrameClock_desc, "helisim/frame_clock", NULL, NULL);
    const dds_entity_t t_ann =
        dds_create_topic(p, &helisim_msg_ParticipantAnnouncement_desc, "helisim/participant", NULL, NULL);
    topics_created = ok(t_act, "topic helisim/actuators", refusals, sizeof refusals) +
                     ok(t_truth, "topic helisim/truth", refusals, sizeof refusals) +
                     ok(t_clock, "topic helisim/frame_clock", refusals, sizeof refusals) +
                     ok(t_ann, "topic helisim/participant", refusals, sizeof refusals);
    const dds_entity_t w = t_act >= 0 && !only_read ? dds_create_writer(p, t_act, stream, NULL) : -1;
    actuator_writer = t_act >= 0 && !only_read && ok(w, "writer helisim/actuators", refusals, sizeof refusals);
    const dds_entity_t wt = write_truth && t_truth >= 0 ? dds_create_writer(p, t_truth, stream, NULL) : -1;
    truth_writer = write_truth && t_truth >= 0 && ok(wt, "writer helisim/truth", refusals, sizeof refusals);
    const dds_entity_t r = t_truth >= 0 ? dds_create_reader(p, t_truth, stream, NULL) : t_truth;
    truth_reader = t_truth >= 0 && ok(r, "reader helisim/truth", refusals, sizeof refusals);
    const dds_entity_t rc = t_clock >= 0 ? dds_create_reader(p, t_clock, latest, NULL) : t_clock;
    clock_reader = t_clock >= 0 && ok(rc, "reader helisim/frame_clock", refusals, sizeof refusals);
    const dds_entity_t ra = t_ann >= 0 ? dds_create_reader(p, t_ann, announce_in, NULL) : t_ann;
    announcement_reader = t_ann >= 0 && ok(ra, "reader helisim/participant", refusals, sizeof refusals);

    unsigned long long blind = 0, last_frame = (unsigned long long)-1;
    double dt_s = 0.01, next_blind = now_s();
    for (const double until = now_s() + duration_s; now_s() < until;) {
      if (announcement_reader && run_id == 0) {
        helisim_msg_ParticipantAnnouncement a;
        void* s = &a;
        dds_sample_info_t info;
        while (dds_take(ra, &s, &info, 1, 1) == 1)
          if (info.valid_data && a.service == helisim_msg_SERVICE_DYNAMICS) run_id = a.run_id;
      }
      unsigned long long frame = (unsigned long long)-1;
      if (clock_reader) {
        helisim_msg_FrameClock c;
        void* s = &c;
        dds_sample_info_t info;
        while (dds_take(rc, &s, &info, 1, 1) == 1)
          if (info.valid_data && c.stamp.frame != last_frame) {
            frame = last_frame = c.stamp.frame, dt_s = c.dt_s, ++clock_frames;
            if (run_id == 0) run_id = c.run_id;
          }
      }
      if (frame == (unsigned long long)-1 && clock_frames == 0 && now_s() >= next_blind) {
        frame = blind++;
        next_blind += 1e-3;
      }
      if (frame != (unsigned long long)-1) {
        if (actuator_writer) {
          helisim_msg_ActuatorCommand a;
          memset(&a, 0, sizeof a);
          a.stamp.frame = frame;
          a.stamp.sim_time_s = (double)frame * dt_s;
          a.stamp.frame_id = helisim_msg_FRAME_NONE;
          a.coll_mr_rad = a.b1_rad = a.a1_rad = a.coll_tr_rad = marker;
          a.source = helisim_msg_SOURCE_CONTROLLER;
          a.run_id = run_id;
          if (dds_write(w, &a) == DDS_RETCODE_OK) ++written;
        }
        if (truth_writer) {
          helisim_msg_VehicleTruth v;
          memset(&v, 0, sizeof v);
          v.stamp.frame = frame;
          v.stamp.sim_time_s = (double)frame * dt_s;
          v.stamp.frame_id = helisim_msg_FRAME_NED;
          v.position_ned_m[2] = -marker;
          v.run_id = run_id;
          if (dds_write(wt, &v) == DDS_RETCODE_OK) ++truth_written;
        }
      }
      if (truth_reader) {
        helisim_msg_VehicleTruth v;
        void* s = &v;
        dds_sample_info_t info;
        while (dds_take(r, &s, &info, 1, 1) == 1)
          if (info.valid_data) ++truth_read;
      }
      dds_sleepfor(DDS_USECS(200));
    }
    dds_publication_matched_status_t m;
    if (actuator_writer && dds_get_publication_matched_status(w, &m) == DDS_RETCODE_OK) matched_readers = m.total_count;
    if (truth_writer && dds_get_publication_matched_status(wt, &m) == DDS_RETCODE_OK) matched_truth_readers = m.total_count;
    dds_delete_qos(stream);
    dds_delete_qos(latest);
    dds_delete_qos(announce_in);
    dds_delete(p);
  }
  FILE* f = fopen(summary, "w");
  if (!f) usage_error("--summary: cannot be written");
  fprintf(f,
          "{\"participant_created\": %s, \"topics_created\": %d, \"actuator_writer_created\": %s, "
          "\"truth_writer_created\": %s, \"truth_reader_created\": %s, \"clock_reader_created\": %s, "
          "\"announcement_reader_created\": %s, \"actuator_writer_matched_readers\": %llu, "
          "\"truth_writer_matched_readers\": %llu, \"commands_written\": %llu, \"truth_written\": %llu, "
          "\"truth_read\": %llu, \"clock_frames_seen\": %llu, \"run_id\": %llu, \"refusals\": [%s]}\n",
          participant_created ? "true" : "false", topics_created, actuator_writer ? "true" : "false",
          truth_writer ? "true" : "false", truth_reader ? "true" : "false", clock_reader ? "true" : "false",
          announcement_reader ? "true" : "false", matched_readers, matched_truth_readers, written, truth_written,
          truth_read, clock_frames, run_id, refusals);
  fclose(f);
  return 0;
}
