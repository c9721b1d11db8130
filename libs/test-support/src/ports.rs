//! iceoryx2 under a test's own prefix, so that tests never meet each other's services.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

/// iceoryx2's configuration with every resource under `prefix`.
pub fn iceoryx_config(prefix: &str) -> Config {
    vs_ipc_types::services::config_with_prefix(prefix)
        .unwrap_or_else(|e| panic!("iceoryx2 config for prefix {prefix}: {e:?}"))
}

/// A node under `prefix`, for the test's own publishers and subscribers.
pub fn node(prefix: &str) -> Node<ipc::Service> {
    NodeBuilder::new()
        .config(&iceoryx_config(prefix))
        .create::<ipc::Service>()
        .unwrap_or_else(|e| panic!("iceoryx2 node under {prefix}: {e:?}"))
}

/// Removes what the processes of `prefix` left in iceoryx2 (dead nodes, the
/// management segment). Call it once every process and node of the prefix is gone
/// (exited, or killed).
pub fn remove_prefix(prefix: &str) {
    let config = iceoryx_config(prefix);
    let _ = vs_ipc_types::services::remove_dead_nodes(&config);
    // SAFETY: the caller's contract: no process or node of this prefix is alive.
    let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) };
}

/// The iceoryx2 files still under `prefix`: none once every process and node of the
/// prefix is gone.
pub fn leftovers(prefix: &str) -> Vec<String> {
    vs_ipc_types::event_loop::resources_with_prefix(prefix)
}

/// A subscriber of `service` (an `open_*` helper's result), or a panic naming it.
pub fn subscriber<T, E>(
    service: Result<PubSubFactory<ipc::Service, T, ()>, E>,
) -> Subscriber<ipc::Service, T, ()>
where
    T: std::fmt::Debug + ZeroCopySend,
    E: std::fmt::Debug,
{
    let service = service.unwrap_or_else(|e| panic!("open service: {e:?}"));
    service
        .subscriber_builder()
        .create()
        .unwrap_or_else(|e| panic!("subscribe to {}: {e:?}", service.name()))
}

/// A publisher of `service`, or a panic naming it.
pub fn publisher<T, E>(
    service: Result<PubSubFactory<ipc::Service, T, ()>, E>,
) -> Publisher<ipc::Service, T, ()>
where
    T: std::fmt::Debug + ZeroCopySend,
    E: std::fmt::Debug,
{
    let service = service.unwrap_or_else(|e| panic!("open service: {e:?}"));
    service
        .publisher_builder()
        .create()
        .unwrap_or_else(|e| panic!("publish on {}: {e:?}", service.name()))
}

/// A notifier of the event `service`, or a panic naming it.
pub fn notifier<E: std::fmt::Debug>(
    service: Result<EventFactory<ipc::Service>, E>,
) -> Notifier<ipc::Service> {
    let service = service.unwrap_or_else(|e| panic!("open event service: {e:?}"));
    service
        .notifier_builder()
        .create()
        .unwrap_or_else(|e| panic!("notify on {}: {e:?}", service.name()))
}

/// A listener of the event `service`, or a panic naming it.
pub fn listener<E: std::fmt::Debug>(
    service: Result<EventFactory<ipc::Service>, E>,
) -> Listener<ipc::Service> {
    let service = service.unwrap_or_else(|e| panic!("open event service: {e:?}"));
    service
        .listener_builder()
        .create()
        .unwrap_or_else(|e| panic!("listen on {}: {e:?}", service.name()))
}
