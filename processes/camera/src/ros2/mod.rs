//! Camera backend `ros2`: the images of a ROS 2 camera (`sensor_msgs/Image` or
//! `CompressedImage`, best-effort so that it matches both reliable and best-effort
//! publishers), held against its `CameraInfo`.
//!
//! Every frame carries its header's stamp carried onto the local monotonic clock
//! ([`vs_ros2::stamps`]), so control's staleness limit reads the image's true age.
//! A message that cannot be used (an encoding, a size or data that does not fit,
//! a `CameraInfo` that contradicts the deployment) is dropped and its problem logged
//! once, naming the topic: vision then reports no frame and control holds, and the
//! process never exits on what a peer sends, so a bad camera is no crash loop.

pub mod camera_info;
pub mod config;
pub mod decode;

use anyhow::Result;
pub use config::{ImageTransport, Ros2CameraConfig};
use decode::Unusable;
use opencv::core::Mat;
use opencv::prelude::*;
use std::collections::HashSet;
use vs_imaging::calibration::CameraCalibration;
use vs_ros2::messages::{CameraInfo, CompressedImage, Header, Image};
use vs_ros2::stamps::{self, LocalStamp};
use vs_ros2::{qos, Ros2Node, Subscription};

/// How long without any image before the camera says so.
const NO_IMAGE_WARNING: std::time::Duration = std::time::Duration::from_secs(3);

/// A frame from the camera, ready for the shared-memory frame.
pub struct Ros2Frame {
    /// Gray or BGR, 8 bits.
    pub image: Mat,
    /// Its capture time on the local clock.
    pub stamp: LocalStamp,
}

enum Images {
    Raw(Subscription<Image>),
    Compressed(Subscription<CompressedImage>),
}

/// Whether the calibration the images come with may be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum InfoState {
    /// No `CameraInfo` yet: frames are held back.
    Waiting,
    /// The last `CameraInfo` agrees with the deployment.
    Agrees,
    /// The last one contradicts it: frames are held back.
    Contradicts,
}

/// The problems logged already: each kind is logged once.
#[derive(Debug, Default)]
struct Problems(HashSet<&'static str>);

impl Problems {
    /// Logs `why` the first time a problem of `kind` happens on `topic`.
    fn report(&mut self, kind: &'static str, topic: &str, why: &str) {
        if self.0.insert(kind) {
            tracing::error!(
                topic,
                problem = kind,
                "{why}; such messages are dropped (logged once)"
            );
        }
    }
}

/// The ROS 2 camera.
pub struct Ros2Camera {
    // The readers drop before the node, whose participant owns them.
    images: Images,
    info: Option<Subscription<CameraInfo>>,
    info_state: InfoState,
    image_topic: String,
    info_topic: String,
    calibration: CameraCalibration,
    size: (u32, u32),
    problems: Problems,
    /// Frames dropped as unusable.
    pub dropped: u64,
    /// When the camera subscribed, and whether any image came since.
    started: std::time::Instant,
    heard: bool,
    /// The image type, for messages.
    image_type: &'static str,
    _node: Ros2Node,
}

impl Ros2Camera {
    /// Joins the graph and subscribes. `calibration` and `size` (w, h) are the
    /// deployment's, which vision measures with.
    pub fn new(
        cfg: &Ros2CameraConfig,
        calibration: CameraCalibration,
        size: (u32, u32),
    ) -> Result<Self> {
        let mut node = Ros2Node::open(&cfg.participant(), &cfg.namespace, &cfg.node_name)?;
        let q = qos::sensor_data(cfg.qos_depth);
        let image_topic = cfg.subscribed_image_topic();
        let images = match cfg.transport {
            ImageTransport::Raw => Images::Raw(node.subscription(&image_topic, q.clone())?),
            ImageTransport::Compressed => {
                Images::Compressed(node.subscription(&image_topic, q.clone())?)
            }
        };
        let info = if cfg.camera_info_topic.trim().is_empty() {
            None
        } else {
            Some(node.subscription(&cfg.camera_info_topic, q)?)
        };
        tracing::info!(image = %image_topic, camera_info = %cfg.camera_info_topic, "ROS 2 camera subscribed");
        Ok(Self {
            images,
            info_state: if info.is_some() {
                InfoState::Waiting
            } else {
                InfoState::Agrees
            },
            info,
            image_topic,
            info_topic: cfg.camera_info_topic.clone(),
            calibration,
            size,
            problems: Problems::default(),
            dropped: 0,
            started: std::time::Instant::now(),
            heard: false,
            image_type: match cfg.transport {
                ImageTransport::Raw => "sensor_msgs/Image",
                ImageTransport::Compressed => "sensor_msgs/CompressedImage",
            },
            _node: node,
        })
    }

    /// Takes in the newest `CameraInfo`, if any.
    fn take_camera_info(&mut self) {
        let Some(sub) = &self.info else { return };
        let mut newest = None;
        loop {
            match sub.take() {
                Ok(Some((info, _))) => newest = Some(info),
                Ok(None) => break,
                Err(e) => {
                    let why = format!("CameraInfo that does not decode: {e:?}");
                    self.problems
                        .report("camera_info_decode", &self.info_topic, &why);
                    break;
                }
            }
        }
        let Some(info) = newest else { return };
        let topic = &self.info_topic;
        match camera_info::check(&info, &self.calibration, self.size) {
            Ok(()) => {
                if self.info_state != InfoState::Agrees {
                    tracing::info!(topic = %topic, "CameraInfo agrees with the deployment's calibration");
                }
                self.info_state = InfoState::Agrees;
            }
            Err(why) => {
                self.info_state = InfoState::Contradicts;
                self.problems.report(
                    "camera_info",
                    topic,
                    &format!("CameraInfo cannot be used ({why}); the images are held back"),
                );
            }
        }
    }

    /// The newest image received since the last call, decoded; `None` if none came
    /// or it could not be used.
    fn take_image(&mut self) -> Option<(Result<Mat, Unusable>, Header)> {
        fn newest<M>(sub: &Subscription<M>) -> (Option<M>, Option<String>)
        where
            M: serde::de::DeserializeOwned + 'static,
        {
            let mut last = None;
            loop {
                match sub.take() {
                    Ok(Some((m, _))) => last = Some(m),
                    Ok(None) => return (last, None),
                    Err(e) => return (last, Some(format!("{e:?}"))),
                }
            }
        }
        let (decoded, error) = match &self.images {
            Images::Raw(s) => {
                let (m, e) = newest(s);
                (m.map(|m| (decode::raw(&m), m.header)), e)
            }
            Images::Compressed(s) => {
                let (m, e) = newest(s);
                (m.map(|m| (decode::compressed(&m), m.header)), e)
            }
        };
        if let Some(e) = error {
            self.problems.report(
                "image_decode",
                &self.image_topic,
                &format!("an image message that does not decode as CDR: {e}"),
            );
        }
        decoded
    }

    /// The newest usable frame since the last call.
    pub fn poll(&mut self) -> Option<Ros2Frame> {
        self.take_camera_info();
        let Some((image, header)) = self.take_image() else {
            if !self.heard && self.started.elapsed() > NO_IMAGE_WARNING {
                let why = format!("no {} for {} s: is the camera publishing, on this topic and with this type? (a publisher of another type matches nothing)", self.image_type, NO_IMAGE_WARNING.as_secs());
                self.problems.report("no_images", &self.image_topic, &why);
            }
            return None;
        };
        self.heard = true;
        let image = match image {
            Ok(i) => i,
            Err(u) => {
                self.dropped += 1;
                self.problems.report(u.kind, &self.image_topic, &u.why);
                return None;
            }
        };
        let (w, h) = (image.cols() as u32, image.rows() as u32);
        if (w, h) != self.size {
            self.dropped += 1;
            let why = format!(
                "a {w}x{h} image from a camera configured as {}x{} in [scene] camera",
                self.size.0, self.size.1
            );
            self.problems.report("image_size", &self.image_topic, &why);
            return None;
        }
        if self.info_state != InfoState::Agrees {
            self.dropped += 1;
            if self.info_state == InfoState::Waiting {
                self.problems.report("camera_info_missing", &self.info_topic, "images arrive but no CameraInfo yet; they are held back until one agrees with the deployment");
            }
            return None;
        }
        let stamp = stamps::to_monotonic(
            header.stamp,
            stamps::wall_ns(),
            vs_ipc_types::monotonic_ns(),
        );
        if stamp.unstamped {
            self.problems.report(
                "unstamped",
                &self.image_topic,
                "images carry no stamp: their age is taken as zero",
            );
        } else if stamp.from_the_future {
            self.problems.report("future_stamp", &self.image_topic, "image stamps are ahead of this host's clock (are the clocks synchronised?): their age is taken as zero");
        }
        Some(Ros2Frame { image, stamp })
    }
}
