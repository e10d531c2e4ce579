#pragma once
/// @file recorder_rows.hpp
/// The recorder's rows, each declared once, here: one table per topic, and for each a list of the topic's members
/// that become its columns. From that one list come the row struct, its HDF5 schema (column names, types and order in
/// the file) and the copy from the DDS sample. A row starts with `frame`, `sim_time_s` (the sample's stamp) and
/// `receive_wall_time_s`, then has the listed members in the listed order; the stamp's frame_id and the run_id are
/// not recorded. A column has the IDL member's name and length, and its type: double -> float64,
/// unsigned long long -> uint64, boolean -> uint8 (0 or 1), an enum -> uint32.
///
/// Adding a field to a topic is one line here. E.g. after `double rotor_speed_rad_s;  // [rad/s]` in VehicleTruth
/// (idl/vehicle_state.idl), the line `X(rotor_speed_rad_s) \` after `X(hub_height_agl_m) \` in HELISIM_TRUTH_COLUMNS
/// puts the column `rotor_speed_rad_s` (float64) after `hub_height_agl_m` in every file the recorder writes from then
/// on. tests/recorder/recorder_rows_test.cpp fails for a member of a topic that is in no list (or one copied wrong),
/// so a field added to the IDL cannot be left out of the dataset unnoticed.

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "actuators.h"
#include "clock.h"
#include "dataset_writer.hpp"
#include "environment.h"
#include "pilot.h"
#include "ranging.h"
#include "sensors.h"
#include "vehicle_state.h"

// The columns of each table: X(member) per member of the topic's IDL struct, in the file's column order.

#define HELISIM_TRUTH_COLUMNS(X) \
  X(position_ned_m)              \
  X(velocity_ned_m_s)            \
  X(velocity_body_m_s)           \
  X(quaternion_wxyz)             \
  X(euler_rad)                   \
  X(rates_body_rad_s)            \
  X(accel_body_m_s2)             \
  X(rotor_tilt_rad)              \
  X(thrust_mr_n)                 \
  X(inflow_mr_m_s)               \
  X(controls_applied_rad)        \
  X(command_frame)               \
  X(rejected_commands)           \
  X(stale_frames)                \
  X(ground_effect_thrust_ratio)  \
  X(hub_height_agl_m)            \
  /* the end of the list */

#define HELISIM_SENSOR_COLUMNS(X) \
  X(gyro_rad_s)                   \
  X(accel_m_s2)                   \
  X(euler_rad)                    \
  X(mag_body)                     \
  X(gps_position_ned_m)           \
  X(gps_velocity_ned_m_s)         \
  X(gps_valid)                    \
  /* the end of the list */

#define HELISIM_RANGING_COLUMNS(X) \
  X(height_agl_m)                  \
  X(range_m)                       \
  X(valid)                         \
  /* the end of the list */

#define HELISIM_ACTUATOR_COLUMNS(X) \
  X(coll_mr_rad)                    \
  X(b1_rad)                         \
  X(a1_rad)                         \
  X(coll_tr_rad)                    \
  X(source)                         \
  /* the end of the list */

#define HELISIM_CLOCK_COLUMNS(X) \
  X(dt_s)                        \
  X(mode)                        \
  X(stopping)                    \
  /* the end of the list */

#define HELISIM_ENVIRONMENT_COLUMNS(X) \
  X(wind_ned_m_s)                      \
  X(gust_body_m_s)                     \
  X(air_density_kg_m3)                 \
  /* the end of the list */

#define HELISIM_PILOT_COLUMNS(X) \
  X(coll_mr_rad)                 \
  X(b1_rad)                      \
  X(a1_rad)                      \
  X(coll_tr_rad)                 \
  X(rate_cmd_rad_s)              \
  X(climb_cmd_m_s)               \
  X(raw)                         \
  X(pilot_selected)              \
  X(valid)                       \
  X(fault)                       \
  X(frozen_channel)              \
  X(events)                      \
  X(device_faults)               \
  X(freeze_faults)               \
  X(reconnects)                  \
  /* the end of the list */

#define HELISIM_DONE_COLUMNS(X) \
  X(service)                    \
  /* the end of the list */

namespace helisim::recorder {

namespace detail {
/// The column type of an IDL member type: boolean as uint8, an enum as uint32, arrays element by element.
template <class T, class = void>
struct ColumnOf {
  using type = T;
};
template <>
struct ColumnOf<bool> {
  using type = std::uint8_t;
};
template <class T>
struct ColumnOf<T, std::enable_if_t<std::is_enum_v<T>>> {
  static_assert(sizeof(T) <= 4, "an IDL enum is 32 bits");
  using type = std::uint32_t;
};
template <class T, std::size_t N>
struct ColumnOf<T[N]> {
  using type = typename ColumnOf<T>::type[N];
};
}  // namespace detail

/// The column type of the IDL member type `Member` (see the file comment).
template <class Member>
using ColumnType = typename detail::ColumnOf<Member>::type;

/// Copies an IDL member into its column.
template <class Column, class Member>
void copy_column(Column& to, const Member& from) {
  to = static_cast<Column>(from);
}
template <class Column, class Member, std::size_t N>
void copy_column(Column (&to)[N], const Member (&from)[N]) {
  for (std::size_t i = 0; i < N; ++i) copy_column(to[i], from[i]);
}

}  // namespace helisim::recorder

#define HELISIM_ROW_MEMBER_(member) ::helisim::recorder::ColumnType<decltype(Sample::member)> member;
#define HELISIM_ROW_FIELD_(member) HELISIM_SCHEMA_FIELD(columns, Self, member);
#define HELISIM_ROW_COPY_(member) ::helisim::recorder::copy_column(member, sample.member);

/// Declares struct `Row`: the row of table `table_name` for samples of `SampleType`, with the columns `COLUMNS`
/// (an X-macro list as above). `Row::schema()` is its HDF5 schema, `row.fill(sample, receive_wall_time_s)` fills
/// it. A trivially copyable, standard-layout struct: what DatasetWriter::append_record() and read_records() take.
#define HELISIM_RECORDER_ROW(Row, SampleType, table_name, COLUMNS)               \
  struct Row {                                                                   \
    using Sample = SampleType;                                                   \
    using Self = Row;                                                            \
    static constexpr const char* kTable = table_name;                            \
    std::uint64_t frame;                                                         \
    double sim_time_s;                                                           \
    double receive_wall_time_s;                                                  \
    COLUMNS(HELISIM_ROW_MEMBER_)                                                 \
    static ::helisim::recorder::TableSchema schema() {                           \
      ::helisim::recorder::TableSchema columns;                                  \
      HELISIM_ROW_FIELD_(frame)                                                  \
      HELISIM_ROW_FIELD_(sim_time_s)                                             \
      HELISIM_ROW_FIELD_(receive_wall_time_s)                                    \
      COLUMNS(HELISIM_ROW_FIELD_)                                                \
      return columns;                                                            \
    }                                                                            \
    void fill(const Sample& sample, double receive_time_s) {                     \
      frame = sample.stamp.frame;                                                \
      sim_time_s = sample.stamp.sim_time_s;                                      \
      receive_wall_time_s = receive_time_s;                                      \
      COLUMNS(HELISIM_ROW_COPY_)                                                 \
    }                                                                            \
  };                                                                             \
  static_assert(std::is_trivially_copyable_v<Row> && std::is_standard_layout_v<Row>, #Row " is copied as bytes")

namespace helisim::recorder {

HELISIM_RECORDER_ROW(TruthRow, helisim_msg_VehicleTruth, "helisim_truth", HELISIM_TRUTH_COLUMNS);
HELISIM_RECORDER_ROW(SensorRow, helisim_msg_SensorSample, "helisim_sensors", HELISIM_SENSOR_COLUMNS);
HELISIM_RECORDER_ROW(RangingRow, helisim_msg_Ranging, "helisim_ranging", HELISIM_RANGING_COLUMNS);
HELISIM_RECORDER_ROW(ActuatorRow, helisim_msg_ActuatorCommand, "helisim_actuators", HELISIM_ACTUATOR_COLUMNS);
HELISIM_RECORDER_ROW(ClockRow, helisim_msg_FrameClock, "helisim_frame_clock", HELISIM_CLOCK_COLUMNS);
HELISIM_RECORDER_ROW(EnvironmentRow, helisim_msg_EnvironmentSample, "helisim_environment",
                     HELISIM_ENVIRONMENT_COLUMNS);
HELISIM_RECORDER_ROW(DoneRow, helisim_msg_FrameDone, "helisim_frame_done", HELISIM_DONE_COLUMNS);
HELISIM_RECORDER_ROW(PilotRow, helisim_msg_PilotCommand, "helisim_pilot", HELISIM_PILOT_COLUMNS);

}  // namespace helisim::recorder
