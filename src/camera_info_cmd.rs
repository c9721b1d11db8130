//! `vservo camera-info --config CFG --out FILE.yml`: the calibration of a ROS 2
//! camera, taken from its `sensor_msgs/CameraInfo` into the OpenCV file that the
//! deployment's `[scene] calibration_file` then names. Vision reads its calibration
//! when it starts, and the ROS 2 camera holds every `CameraInfo` against it while it
//! runs (`processes/camera/src/ros2/camera_info.rs`), so the file is what a camera's
//! own calibration becomes the pipeline's through.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use vs_camera::ros2::camera_info::calibration_of;
use vs_ros2::messages::CameraInfo;
use vs_ros2::{qos, Ros2Node};

use crate::run::deployment_file::DeploymentFile;

/// `vservo camera-info`'s command line.
#[derive(Debug, Clone, clap::Args)]
pub struct CameraInfoOptions {
    /// Deployment file: its `[camera.ros2]` names the topic, the domain and the
    /// interfaces; its `[scene] camera` the image size.
    #[arg(long)]
    pub config: PathBuf,
    /// The calibration file to write (OpenCV FileStorage YAML).
    #[arg(long)]
    pub out: PathBuf,
    /// How long to wait for a `CameraInfo`, s.
    #[arg(long, default_value_t = 10.0, value_parser = crate::args::parse_positive_s)]
    pub wait_s: f64,
}

/// Waits for one `CameraInfo`, checks it and writes its calibration.
pub fn run(opts: &CameraInfoOptions) -> Result<()> {
    let file: DeploymentFile = vs_deployment::load(&opts.config)?;
    let cfg = &file.camera.ros2;
    let topic = cfg.camera_info_topic.trim();
    if topic.is_empty() {
        bail!(
            "{}: [camera.ros2] camera_info_topic is empty: name the camera's CameraInfo topic",
            opts.config.display()
        );
    }
    // Its own node name: the camera process may be on the graph under its own.
    let name = format!("{}_camera_info", cfg.node_name);
    let mut node = Ros2Node::open(&cfg.participant(), &cfg.namespace, &name)?;
    let sub = node.subscription::<CameraInfo>(topic, qos::sensor_data(cfg.qos_depth))?;
    eprintln!(
        "waiting up to {} s for sensor_msgs/CameraInfo on {topic}",
        opts.wait_s
    );
    let until = Instant::now() + Duration::from_secs_f64(opts.wait_s);
    let info = loop {
        match sub.take() {
            Ok(Some((info, _))) => break info,
            Ok(None) => {}
            Err(e) => bail!("{topic}: a CameraInfo that does not decode: {e:?}"),
        }
        if Instant::now() >= until {
            bail!(
                "no sensor_msgs/CameraInfo on {topic} within {} s (domain {:?}): is the camera running, on this domain, and is the topic's type CameraInfo (ros2 topic info -v {topic})?",
                opts.wait_s,
                cfg.domain_id
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let cal = calibration_of(&info).map_err(|why| anyhow::anyhow!("{topic}: {why}"))?;
    let size = (info.width, info.height);
    let camera = &file.scene.camera;
    if size != (camera.width_px, camera.height_px) {
        bail!(
            "{topic} calibrates {}x{} images, the deployment's [scene] camera is {}x{}: set its width_px and height_px to the camera's image size",
            size.0,
            size.1,
            camera.width_px,
            camera.height_px
        );
    }
    let comment = format!(
        "From sensor_msgs/CameraInfo on {topic} (frame {:?}, distortion model {}), by vservo camera-info",
        info.header.frame_id, info.distortion_model
    );
    vs_imaging::calibration_write::write_camera(&opts.out, &cal, size, &comment)
        .with_context(|| format!("write {}", opts.out.display()))?;
    println!(
        "wrote {}: fx {} fy {} cx {} cy {} px, {} {:?}; set [scene] calibration_file = {:?} in {}",
        opts.out.display(),
        cal.k[(0, 0)],
        cal.k[(1, 1)],
        cal.k[(0, 2)],
        cal.k[(1, 2)],
        info.distortion_model,
        cal.distortion,
        opts.out.display().to_string(),
        opts.config.display()
    );
    Ok(())
}
