//! What this machine allows a fixed-rate loop: the ticks a WaitSet loop misses (a
//! tick more than half a period late, [`vs_ipc_types::TickCounter`]) when it does
//! nothing else, at the drive's 1 kHz and control's 200 Hz, woken by
//! - iceoryx2's `attach_interval` (the baseline: the WaitSet rounds its timeout up to
//!   the next millisecond),
//! - a [`PeriodicTimer`] (a timerfd), as the drive and control now are,
//! - the timer again on SCHED_FIFO 85 pinned to the last CPU, where permitted.
//!
//! The pipeline's own `drive_missed_ticks` cannot be better than this floor.
//!
//! `cargo bench -p vs-ipc-types --bench tick_floor [-- SECONDS]` (default 20 s per row)

use iceoryx2::prelude::*;
use std::time::{Duration, Instant};
use vs_ipc_types::{monotonic_ns, PeriodicTimer, TickCounter, TickCounts};

#[derive(Clone, Copy, PartialEq)]
enum Wake {
    Interval,
    Timer,
}

/// Runs `waitset` for `seconds`, counting a tick whenever `is_tick` says a wake-up
/// was one; the counts, and the p50 and p99 of how late the ticks ran after their due
/// time (from -T/4 to 3T/4: the tick a wake-up counts as), ms.
fn measure(
    waitset: &WaitSet<ipc::Service>,
    mut is_tick: impl FnMut(WaitSetAttachmentId<ipc::Service>) -> bool,
    period: Duration,
    origin: u64,
    seconds: f64,
) -> (TickCounts, f64, f64) {
    let t = period.as_nanos() as u64;
    let mut ticks = TickCounter::new(t, origin);
    let mut late_ms = Vec::new();
    let until = Instant::now() + Duration::from_secs_f64(seconds);
    while Instant::now() < until {
        waitset
            .wait_and_process_once(|id| {
                if is_tick(id) {
                    let now = monotonic_ns();
                    ticks.on_tick(now);
                    let since = now.saturating_sub(origin) + t / 4;
                    late_ms.push((since % t) as f64 * 1e-6 - (t / 4) as f64 * 1e-6);
                }
                CallbackProgression::Continue
            })
            .unwrap();
    }
    late_ms.sort_by(f64::total_cmp);
    let q = |p: f64| {
        late_ms
            .get(((late_ms.len().max(1) - 1) as f64 * p) as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    (ticks.counts(), q(0.5), q(0.99))
}

fn run(period: Duration, wake: Wake, seconds: f64) -> (TickCounts, f64, f64) {
    let waitset = WaitSetBuilder::new().create::<ipc::Service>().unwrap();
    let timer = PeriodicTimer::new(period).unwrap();
    match wake {
        Wake::Interval => {
            let guard = waitset.attach_interval(period).unwrap();
            let origin = monotonic_ns();
            measure(
                &waitset,
                |id| id.has_event_from(&guard),
                period,
                origin,
                seconds,
            )
        }
        Wake::Timer => {
            let guard = waitset.attach_notification(&timer).unwrap();
            let origin = timer.first_expiry_ns();
            measure(
                &waitset,
                |id| id.has_event_from(&guard) && timer.take_expirations() > 0,
                period,
                origin,
                seconds,
            )
        }
    }
}

fn fifo_on_last_cpu() -> bool {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    // SAFETY: this thread's own scheduling, valid pointers.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpus - 1, &mut set);
        let param = libc::sched_param { sched_priority: 85 };
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
            && libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) == 0
    }
}

fn row(name: &str, (c, p50, p99): (TickCounts, f64, f64)) {
    println!(
        "| {name} | {} | {} | {:.3}% | {p50:.3} | {p99:.3} |",
        c.ticks,
        c.missed,
        100.0 * c.missed as f64 / c.ticks.max(1) as f64
    );
}

fn main() {
    let seconds: f64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(20.0);
    println!("{seconds} s per row; lateness of each wake-up after its tick's due time\n\n| loop | ticks | missed | missed share | late p50 (ms) | late p99 (ms) |\n|---|---|---|---|---|---|");
    for (hz, period) in [
        (1000, Duration::from_millis(1)),
        (200, Duration::from_millis(5)),
    ] {
        row(
            &format!("{hz} Hz, attach_interval (baseline)"),
            run(period, Wake::Interval, seconds),
        );
        row(
            &format!("{hz} Hz, timerfd"),
            run(period, Wake::Timer, seconds),
        );
        let rt = std::thread::spawn(move || {
            fifo_on_last_cpu().then(|| run(period, Wake::Timer, seconds))
        })
        .join()
        .unwrap();
        match rt {
            Some(c) => row(
                &format!("{hz} Hz, timerfd, SCHED_FIFO 85 on the last CPU"),
                c,
            ),
            None => println!("| {hz} Hz, timerfd, SCHED_FIFO | not permitted here | | | | |"),
        }
    }
}
