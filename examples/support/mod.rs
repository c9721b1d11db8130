//! What the examples that run the `vservo` binary share: their options, the binary,
//! a free loopback port and a median.
#![allow(dead_code)]

use std::path::PathBuf;

/// The value after `name` in `args`, or `default`.
pub fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// `target/release/vservo`, beside this example's `examples/` folder.
pub fn vservo() -> PathBuf {
    std::env::current_exe()
        .expect("this example's path")
        .parent()
        .and_then(|p| p.parent())
        .expect("target/release")
        .join("vservo")
}

/// A loopback port nobody listens on now.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .expect("bind a loopback port")
        .local_addr()
        .expect("its address")
        .port()
}

/// The median; NaN for none.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}
