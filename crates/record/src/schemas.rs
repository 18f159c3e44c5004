//! Topic names, schema names and the embedded JSON Schemas.

use ridesim_model::Wheel;

/// `foxglove.FrameTransforms` topic: `world → body → wheel_*`.
pub const TOPIC_TF: &str = "/tf";
/// `foxglove.SceneUpdate` topic: body box, wheel cylinders, road under both tracks.
pub const TOPIC_SCENE: &str = "/scene";
/// `ridesim.Body` topic.
pub const TOPIC_BODY: &str = "/body";

/// The `ridesim.Wheel` topic of a wheel (`/wheel/fl`, ...).
pub const fn wheel_topic(w: Wheel) -> &'static str {
    match w {
        Wheel::FL => "/wheel/fl",
        Wheel::FR => "/wheel/fr",
        Wheel::RL => "/wheel/rl",
        Wheel::RR => "/wheel/rr",
    }
}

/// Schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";

/// Name and JSON Schema of each schema the recorder writes.
pub const SCHEMAS: [(&str, &str); 4] = [
    (
        "foxglove.FrameTransforms",
        include_str!("../schemas/foxglove.FrameTransforms.json"),
    ),
    (
        "foxglove.SceneUpdate",
        include_str!("../schemas/foxglove.SceneUpdate.json"),
    ),
    ("ridesim.Body", include_str!("../schemas/ridesim.Body.json")),
    (
        "ridesim.Wheel",
        include_str!("../schemas/ridesim.Wheel.json"),
    ),
];

/// Every topic with its schema name, in channel-id order (ids 1..=7).
pub const TOPICS: [(&str, &str); 7] = [
    (TOPIC_TF, "foxglove.FrameTransforms"),
    (TOPIC_SCENE, "foxglove.SceneUpdate"),
    (TOPIC_BODY, "ridesim.Body"),
    ("/wheel/fl", "ridesim.Wheel"),
    ("/wheel/fr", "ridesim.Wheel"),
    ("/wheel/rl", "ridesim.Wheel"),
    ("/wheel/rr", "ridesim.Wheel"),
];
