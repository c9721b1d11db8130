//! The serial backend against a simulated motor-controller board on the other end of
//! a pseudo-terminal: round trips at 1 kHz, odometry, rejected frames, silence and
//! reconnection, board faults that latch until a re-arm, a board restart, a port that
//! never drains, and the zero command on the way out.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::{Duration, Instant};
use vs_drive::serial::board_sim::{BoardMode, Pty, SimBoard};
use vs_drive::serial::frame::StatusFlags;
use vs_drive::serial::kinematics::DiffDrive;
use vs_drive::serial::link::SerialLinkConfig;
use vs_drive::serial::{SerialBase, SerialConfig};
use vs_geometry::Pose2;
use vs_geometry::{LimitsConfig, Twist};
use vs_ipc_types::DriveFault;

const BASE: DiffDrive = DiffDrive {
    wheel_radius_m: 0.05,
    track_width_m: 0.3,
    ticks_per_revolution: 4096.0,
};

/// One test at a time: each runs a 1 kHz host loop against a board thread, and nine
/// of them side by side on a two-core machine starve each other past the link's
/// 50 ms status timeout.
static SERIAL: Mutex<()> = Mutex::new(());

/// A pty with the simulated board on its master end.
fn board() -> (SimBoard, PathBuf, std::fs::File) {
    let pty = Pty::open().unwrap();
    (SimBoard::start(pty.master, BASE), pty.slave_path, pty.slave)
}

fn serial_base(path: PathBuf) -> SerialBase {
    serial_base_with(
        path,
        LimitsConfig {
            dead_zone_v_m_s: 0.0,
            dead_zone_omega_rad_s: 0.0,
            ..LimitsConfig::default()
        },
    )
}

fn serial_base_with(path: PathBuf, limits: LimitsConfig) -> SerialBase {
    let cfg = SerialConfig {
        link: SerialLinkConfig {
            path,
            baud: 115_200,
            status_timeout_ms: 50,
            reconnect_interval_ms: 100,
        },
        base: BASE,
    };
    SerialBase::new(cfg, limits, Pose2::new(0.0, 0.0, 0.0), 100_000_000)
}

/// Runs the host at 1 kHz for `steps` with a fresh command each step.
fn drive(host: &mut SerialBase, steps: u32, cmd: Twist) {
    let start = Instant::now();
    let period = Duration::from_millis(1);
    for k in 0..steps {
        let now_ns = start.elapsed().as_nanos() as u64;
        host.on_command(cmd, now_ns, now_ns);
        host.step(1e-3, now_ns);
        let next = start + period * (k + 1);
        std::thread::sleep(next.saturating_duration_since(Instant::now()));
    }
}

#[test]
fn commands_round_trip_at_1_khz_and_odometry_follows_the_board() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (board, path, _slave) = board();
    let mut host = serial_base(path);
    drive(&mut host, 2000, Twist::new(0.3, 0.5));
    let c = host.counters();
    eprintln!("{c:?}");
    assert!(c.commands_sent >= 1990, "{c:?}");
    assert!(
        c.statuses_accepted as f64 >= 0.95 * c.commands_sent as f64,
        "{c:?}"
    );
    assert_eq!(
        (c.crc_errors, c.malformed, c.out_of_sequence, c.timeouts),
        (0, 0, 0, 0),
        "{c:?}"
    );
    assert_eq!(host.fault(), DriveFault::None);
    let truth = board.truth();
    let odo = host.odometry();
    eprintln!("board {truth:?}, odometry {odo:?}");
    assert!(truth.x_m > 0.3, "the board moved: {truth:?}");
    // The board integrated one more command interval than it reported.
    assert!(
        (truth.x_m - odo.x_m).hypot(truth.y_m - odo.y_m) < 2e-3
            && (truth.theta_rad - odo.theta_rad).abs() < 5e-3,
        "board {truth:?} odometry {odo:?}"
    );
}

#[test]
fn corrupted_and_out_of_sequence_frames_are_rejected_counted_and_never_acted_on() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (board, path, _slave) = board();
    board.set_mode(BoardMode::CorruptSome);
    let mut host = serial_base(path);
    drive(&mut host, 1500, Twist::new(0.2, -0.3));
    let c = host.counters();
    eprintln!("{c:?}");
    assert!(c.crc_errors >= 100, "{c:?}");
    assert!(c.out_of_sequence >= 100, "{c:?}");
    let truth = board.truth();
    let odo = host.odometry();
    assert!(
        (truth.x_m - odo.x_m).hypot(truth.y_m - odo.y_m) < 2e-3,
        "a rejected frame moved odometry: board {truth:?} odometry {odo:?}"
    );
}

#[test]
fn a_silent_board_stops_the_robot_and_the_link_reconnects() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (board, path, _slave) = board();
    let mut host = serial_base(path);
    drive(&mut host, 300, Twist::new(0.3, 0.0));
    assert_eq!(host.fault(), DriveFault::None);
    board.set_mode(BoardMode::Silent);
    drive(&mut host, 400, Twist::new(0.3, 0.0));
    assert_eq!(
        host.fault(),
        DriveFault::LinkDown,
        "no status within 50 ms: stopped"
    );
    assert_eq!(host.applied(), Twist::ZERO);
    board.set_mode(BoardMode::Normal);
    drive(&mut host, 400, Twist::new(0.3, 0.0));
    let c = host.counters();
    eprintln!("{c:?}");
    assert!(c.timeouts >= 1 && c.reconnects >= 1, "{c:?}");
    assert_eq!(host.fault(), DriveFault::None, "reports again: running");
    assert!(host.applied().v_m_s > 0.0);
}

/// Runs the host at 1 kHz for `steps`; returns the wheel commands the board received
/// meanwhile that were not zero.
fn nonzero_setpoints_during(
    board: &SimBoard,
    host: &mut SerialBase,
    steps: u32,
    cmd: Twist,
) -> usize {
    let before = board.received().len();
    drive(host, steps, cmd);
    board.received()[before..]
        .iter()
        .filter(|r| (r.left_mrad_s, r.right_mrad_s) != (0, 0))
        .count()
}

/// Regression (issue 16, defect 2): the gate's fault reset when the board's fault flags
/// cleared, and the next fresh command reached the motors 6.5 ms after an emergency
/// stop was released. Now every board fault latches until an explicit re-arm.
#[test]
fn after_an_emergency_stop_or_motor_fault_clears_no_wheel_command_reaches_the_board_until_rearmed()
{
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for (flag, fault) in [
        (StatusFlags::EMERGENCY_STOP, DriveFault::EmergencyStop),
        (StatusFlags::MOTOR_FAULT, DriveFault::MotorFault),
        (StatusFlags::OVER_CURRENT, DriveFault::OverCurrent),
    ] {
        let (board, path, _slave) = board();
        let mut host = serial_base(path);
        let cmd = Twist::new(0.3, 0.2);
        assert!(nonzero_setpoints_during(&board, &mut host, 300, cmd) > 200);
        board.set_flags(flag);
        drive(&mut host, 100, cmd);
        assert_eq!(host.fault(), fault);
        assert_eq!(board.last_setpoint(), Some((0, 0)), "{fault:?}: stopped");
        assert!(
            host.rearm().is_err(),
            "{fault:?}: no re-arm while the flag is set"
        );
        // Released: fresh commands keep coming for half a second, and none moves it.
        board.set_flags(0);
        let moved = nonzero_setpoints_during(&board, &mut host, 500, cmd);
        assert_eq!(
            moved, 0,
            "{fault:?}: {moved} wheel commands reached the board before the re-arm"
        );
        assert_eq!(host.fault(), DriveFault::AwaitingRearm);
        host.rearm().unwrap();
        assert!(
            nonzero_setpoints_during(&board, &mut host, 200, cmd) > 150,
            "{fault:?}: re-armed, moving again"
        );
        assert_eq!(host.fault(), DriveFault::None);
    }
}

/// A fault flag that sets and clears between two polls of the host still latches.
#[test]
fn a_fault_flag_that_blinks_still_latches() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (board, path, _slave) = board();
    let mut host = serial_base(path);
    let cmd = Twist::new(0.3, 0.0);
    drive(&mut host, 200, cmd);
    board.set_flags(StatusFlags::EMERGENCY_STOP);
    drive(&mut host, 3, cmd);
    board.set_flags(0);
    drive(&mut host, 300, cmd);
    assert_eq!(host.fault(), DriveFault::AwaitingRearm);
}

/// Regression: a board that restarted without the port being reopened had up to ~128
/// status frames rejected as out of sequence (a stop meanwhile), or, where its new
/// sequence happened to look like a forward step, its reset encoder counts integrated
/// as one huge jump of odometry. Both restart points are tried: with the board's
/// sequence past 128 (0 then looks like 56 frames lost) and before (0 looks backwards).
#[test]
fn a_board_that_restarts_is_taken_up_again_without_a_stop_or_a_jump_of_odometry() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for commands_before in [200, 60] {
        let (board, path, _slave) = board();
        let mut host = serial_base(path);
        let cmd = Twist::new(0.3, 0.0);
        drive(&mut host, commands_before, cmd);
        let before = host.counters();
        board.restart();
        drive(&mut host, 300, cmd);
        let c = host.counters();
        eprintln!(
            "after {commands_before}: {c:?}, encoder jumps {}",
            host.encoder_jumps()
        );
        assert!(
            c.out_of_sequence - before.out_of_sequence
                <= u64::from(vs_drive::serial::link::RESYNC_AFTER),
            "{c:?}"
        );
        assert_eq!(c.timeouts, 0, "no stop: {c:?}");
        // Detected once: by the sequence (taken up afresh) or by the counts.
        assert_eq!(host.encoder_jumps() + c.resyncs, 1, "{c:?}");
        assert_eq!(host.fault(), DriveFault::None);
        let (truth, odo) = (board.truth(), host.odometry());
        assert!(
            (truth.x_m - odo.x_m).abs() < 5e-3,
            "odometry jumped with the board's counts: board {truth:?} odometry {odo:?}"
        );
    }
}

/// Regression: the write loop never ended when the port never drained (flow control
/// left on), so the drive hung and ignored SIGTERM.
#[test]
fn a_port_that_never_drains_stops_the_robot_instead_of_hanging_the_drive() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (board, path, _slave) = board();
    let mut host = serial_base(path);
    drive(&mut host, 100, Twist::new(0.3, 0.0));
    board.set_mode(BoardMode::Deaf);
    // However full the port gets, every step returns within a bounded time.
    let start = Instant::now();
    let mut slowest = Duration::ZERO;
    while host.counters().io_errors == 0 {
        let t = Instant::now();
        let now_ns = start.elapsed().as_nanos() as u64;
        host.on_command(Twist::new(0.3, 0.0), now_ns, now_ns);
        host.step(1e-3, now_ns);
        slowest = slowest.max(t.elapsed());
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the port never filled: {:?}",
            host.counters()
        );
    }
    eprintln!(
        "port full after {:?}; slowest step {slowest:?}; {:?}",
        start.elapsed(),
        host.counters()
    );
    assert!(
        slowest < Duration::from_millis(200),
        "a step took {slowest:?}"
    );
    drive(&mut host, 100, Twist::new(0.3, 0.0));
    assert_eq!(host.applied(), Twist::ZERO);
}

/// Regression: the serial backend subtracted the simulator's actuator dead zone,
/// cancelling control's dead-zone compensation on real hardware.
#[test]
fn the_serial_drive_does_not_apply_the_simulated_dead_zone() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (board, path, _slave) = board();
    let limits = LimitsConfig {
        dead_zone_v_m_s: 0.05,
        dead_zone_omega_rad_s: 0.05,
        ..LimitsConfig::default()
    };
    let mut host = serial_base_with(path, limits);
    // 4 cm/s: inside the dead zone, which control has already compensated for.
    drive(&mut host, 300, Twist::new(0.04, 0.0));
    assert!(
        (host.applied().v_m_s - 0.04).abs() < 1e-12,
        "{:?}",
        host.applied()
    );
    let expected = (0.04 / BASE.wheel_radius_m * 1000.0_f64).round() as i32;
    assert_eq!(board.last_setpoint(), Some((expected, expected)));
}

/// Defect 1: the board kept its last setpoint when the drive went away. Dropping the
/// serial base (every way out of the process: a return, an error, a panic's
/// unwinding) commands it to zero.
#[test]
fn dropping_the_serial_drive_even_in_a_panic_commands_the_board_to_zero() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (board, path, _slave) = board();
    let mut host = serial_base(path.clone());
    drive(&mut host, 200, Twist::new(0.3, 0.1));
    assert_ne!(board.last_setpoint(), Some((0, 0)));
    drop(host);
    std::thread::sleep(Duration::from_millis(20)); // the board reads asynchronously
    assert_eq!(board.last_setpoint(), Some((0, 0)));
    // A panic with the base on the stack.
    let panicked = std::thread::spawn(move || {
        let mut host = serial_base(path);
        drive(&mut host, 200, Twist::new(0.3, 0.1));
        panic!("a bug in the drive");
    })
    .join();
    assert!(panicked.is_err());
    std::thread::sleep(Duration::from_millis(20));
    assert_eq!(board.last_setpoint(), Some((0, 0)));
}
