//! The task models from the `gymnasium==1.4.0` wheel, fetched and extracted by `build.rs`.

macro_rules! bundled {
    ($($name:literal),* $(,)?) => {
        /// The bundled XML text of a Gymnasium model file.
        pub fn xml(name: &str) -> Option<&'static str> {
            match name {
                $($name => Some(include_str!(concat!(env!("OUT_DIR"), "/assets/", $name))),)*
                _ => None,
            }
        }
    };
}

bundled!(
    "hopper.xml",
    "walker2d_v5.xml",
    "half_cheetah.xml",
    "swimmer.xml",
    "ant.xml",
    "humanoid.xml",
    "inverted_pendulum.xml",
);
