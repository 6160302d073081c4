//! `imitation.episodes` with `imitation.episodes_seed`: a named random subset of the demonstrations
//! (issue 41's demonstration scaling), read from the shipped Hopper dataset: the episodes the seed
//! names, whole and in the dataset's order, nested across sizes; without a seed, the first ones.

use aeirl_core::dataset::Dataset;
use aeirl_train::config::ConfigSources;
use aeirl_train::imitation::episode_subset;
use aeirl_train::settings::RunConfig;

fn demonstrations(sets: &[&str]) -> Dataset {
    aeirl::plugins::install(&aeirl::builtin_plugins()).unwrap();
    let dir = aeirl::args::default_config_dir();
    let sources = ConfigSources {
        algo: Some("gail".into()),
        task: Some("hopper".into()),
        sets: sets.iter().map(|s| s.to_string()).collect(),
        ..ConfigSources::in_dir(dir.clone())
    };
    let config: RunConfig = aeirl_train::config::load(&sources).unwrap();
    config.validate_imitation().unwrap();
    let spec = config.env.build().unwrap().spec().clone();
    config.imitation.demonstrations(&spec, &dir, 0).unwrap()
}

#[test]
fn a_seeded_subset_keeps_the_episodes_it_names_whole_and_in_order() {
    let all = demonstrations(&[]);
    let (spans, returns) = (all.episodes(), all.episode_returns());
    assert_eq!(spans.len(), 25);
    for (keep, seed) in [(1, 7), (4, 7), (16, 7), (4, 8)] {
        let sub = demonstrations(&[
            &format!("imitation.episodes={keep}"),
            &format!("imitation.episodes_seed={seed}"),
        ]);
        let chosen = episode_subset(25, keep, seed);
        let expected: Vec<f64> = chosen.iter().map(|&e| returns[e]).collect();
        assert_eq!(sub.episode_returns(), expected, "{keep} by seed {seed}");
        let rows: usize = chosen.iter().map(|&e| spans[e].end - spans[e].start).sum();
        assert_eq!(sub.len(), rows, "{keep} by seed {seed}: whole episodes");
        // Each kept episode's rows are the dataset's, row for row.
        let first = spans[chosen[0]];
        assert_eq!(
            &sub.observations[..11 * (first.end - first.start)],
            &all.observations[11 * first.start..11 * first.end]
        );
        assert_eq!(sub.metadata.num_episodes, keep);
    }
    assert_ne!(episode_subset(25, 4, 7), episode_subset(25, 4, 8));
    // Without a seed: the first episodes.
    let head = demonstrations(&["imitation.episodes=4"]);
    assert_eq!(head.episode_returns(), returns[..4].to_vec());
}
