//! The Monte Carlo engine's tests: one binary (see docs/architecture.md).
//!
//! Most batches use a shortened paper scenario (35 s, the two TS-NTSMC
//! controllers) so the whole suite stays within seconds in release.

use std::io::Write;
use std::path::{Path, PathBuf};

use montecarlo::{MonteCarloError, Progress, Shard, TableFormat, merge, run_batch_file};
use sim_runner::Scenario;

mod common;

pub(crate) use common::{
    FINAL_FILES, assert_same_files, cfg, journal_records, short_paper, temp_dir,
};

mod hardening;
mod scale;
mod table;

mod batch {
    use super::*;

    #[test]
    fn jobs_do_not_change_the_bytes() {
        let root = temp_dir("jobs");
        let scenario = short_paper(&root, 35.0);
        let a = run_batch_file(&scenario, &cfg(&root.join("j1"), 6, 1)).unwrap();
        let b = run_batch_file(&scenario, &cfg(&root.join("j2"), 6, 2)).unwrap();
        assert!(a.complete && b.complete);
        assert_eq!((a.computed, b.computed), (6, 6));
        assert_same_files(&root.join("j1"), &root.join("j2"));
        let csv = std::fs::read_to_string(root.join("j1/samples.csv")).unwrap();
        assert_eq!(csv.lines().count(), 1 + 6 * 2);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn shards_merged_equal_the_whole_and_bad_sets_are_refused() {
        let root = temp_dir("shards");
        let scenario = short_paper(&root, 35.0);
        let n = 6;
        run_batch_file(&scenario, &cfg(&root.join("whole"), n, 2)).unwrap();
        let shard_dir = |i: u64| root.join(format!("s{i}"));
        for i in 0..3 {
            let r = run_batch_file(
                &scenario,
                &cfg(&shard_dir(i), n, 1).shard(Shard::new(i, 3).unwrap()),
            )
            .unwrap();
            assert!(r.complete);
            assert_eq!(r.computed, 2);
            // A shard's own files describe its samples only.
            let s = r.summary.unwrap();
            assert_eq!(
                (s.samples_in_file, s.shard),
                (2, Some(Shard { index: i, count: 3 }))
            );
        }
        // Given in any order.
        let dirs = vec![shard_dir(2), shard_dir(0), shard_dir(1)];
        let m = merge(
            &dirs,
            &root.join("merged"),
            Progress::Off,
            TableFormat::Auto,
        )
        .unwrap();
        assert_eq!(m.summary.samples_in_file, 6);
        assert_same_files(&root.join("whole"), &root.join("merged"));
        // The merged folder is a complete batch: rerunning it computes nothing.
        let again = run_batch_file(&scenario, &cfg(&root.join("merged"), n, 1)).unwrap();
        assert_eq!((again.reused, again.computed), (6, 0));
        assert_same_files(&root.join("whole"), &root.join("merged"));

        let err = |dirs: Vec<PathBuf>| {
            merge(&dirs, &root.join("bad"), Progress::Off, TableFormat::Auto)
                .unwrap_err()
                .to_string()
        };
        let e = err(vec![shard_dir(0), shard_dir(1)]);
        assert!(e.contains("shard 2/3 is missing"), "{e}");
        let e = err(vec![shard_dir(0), shard_dir(1), shard_dir(1), shard_dir(2)]);
        assert!(e.contains("shard 1/3 is given twice"), "{e}");
        // Shard 2/3 of another seed.
        let other = root.join("other-seed");
        run_batch_file(
            &scenario,
            &cfg(&other, n, 1).seed(2).shard(Shard::new(2, 3).unwrap()),
        )
        .unwrap();
        let e = err(vec![shard_dir(0), shard_dir(1), other]);
        assert!(
            e.contains("has seed 2") && e.contains("has seed 1") && e.contains("different batches"),
            "{e}"
        );
        // An incomplete shard 1/3: only one of its samples 1, 4.
        let partial = root.join("partial");
        let mut c = cfg(&partial, n, 1).shard(Shard::new(1, 3).unwrap());
        c.stop_after = Some(1);
        let r = run_batch_file(&scenario, &c).unwrap();
        assert!(!r.complete && r.summary.is_none());
        let e = err(vec![shard_dir(0), partial, shard_dir(2)]);
        assert!(
            e.contains("shard 1/3") && e.contains("lacks 1 sample (4)"),
            "{e}"
        );
        // Not a batch folder; merging into an input.
        let e = err(vec![shard_dir(0), root.clone()]);
        assert!(e.contains("not a Monte Carlo batch folder"), "{e}");
        let e = merge(&dirs, &shard_dir(0), Progress::Off, TableFormat::Auto)
            .unwrap_err()
            .to_string();
        assert!(e.contains("is one of the shard folders"), "{e}");
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_killed_batch_resumes_to_the_same_bytes() {
        let root = temp_dir("resume");
        let scenario = short_paper(&root, 35.0);
        let n = 6;
        run_batch_file(&scenario, &cfg(&root.join("straight"), n, 2)).unwrap();

        let dir = root.join("killed");
        let mut c = cfg(&dir, n, 2);
        c.stop_after = Some(2);
        let first = run_batch_file(&scenario, &c).unwrap();
        assert_eq!(
            (first.reused, first.computed, first.complete),
            (0, 2, false)
        );
        assert!(!dir.join("samples.csv").exists());
        // A write cut short by the kill: half a frame.
        let journal = dir.join("journal/samples.bin");
        let records = journal_records(&dir);
        assert_eq!(records.len(), 2);
        let frame = montecarlo::journal::encode_record(&records[1]).unwrap();
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(&journal)
            .unwrap();
        f.write_all(&frame[..frame.len() / 2]).unwrap();
        drop(f);

        c.stop_after = None;
        let second = run_batch_file(&scenario, &c).unwrap();
        assert_eq!(
            (second.reused, second.computed, second.complete),
            (2, 4, true)
        );
        assert_same_files(&root.join("straight"), &dir);
        let scan = montecarlo::journal::read_journal(&dir, n, Shard::WHOLE, |_| {}).unwrap();
        assert_eq!((scan.done, scan.torn), (6, false));
        assert_eq!(scan.valid_len, std::fs::metadata(&journal).unwrap().len());
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn every_ts_ntsmc_sample_converges_by_t_s_under_15_percent() {
        let root = temp_dir("paper8");
        let scenario = short_paper(&root, 35.0);
        let r = run_batch_file(&scenario, &cfg(&root.join("out"), 8, 2)).unwrap();
        let s = r.summary.unwrap();
        assert!(s.diverged.is_empty());
        for c in &s.controllers {
            let t_s = c.specified_time_s.unwrap();
            assert_eq!(c.outcomes.get("completed"), Some(&8), "{}", c.label);
            assert_eq!(
                (c.converged, c.converged_by_t_s),
                (8, Some(8)),
                "{}",
                c.label
            );
            assert_eq!(c.fraction_converged_by_t_s, Some(1.0));
            let t = c.convergence_time_s.unwrap();
            assert!(t.max <= t_s && t.min > 0.8 * t_s, "{}: {t:?}", c.label);
        }
        // The uncertainty is really there: factors spread within ±15 %.
        let csv = std::fs::read_to_string(root.join("out/samples.csv")).unwrap();
        let mut rows = csv.lines();
        let header: Vec<&str> = rows.next().unwrap().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let (f_m, by) = (col("f_m_kg"), col("converged_by_t_s"));
        let fs: Vec<f64> = rows
            .map(|r| {
                let cells: Vec<&str> = r.split(',').collect();
                assert_eq!(cells[by], "true");
                cells[f_m].parse().unwrap()
            })
            .collect();
        assert!(fs.iter().all(|f| (0.85..=1.15).contains(f)));
        assert!(fs.iter().any(|f| *f < 0.97) && fs.iter().any(|f| *f > 1.03));
        // The sensitivity table leaves out the zero nominal values.
        let left: Vec<&str> = s
            .sensitivity
            .left_out
            .iter()
            .map(|l| l.param.as_str())
            .collect();
        assert_eq!(left, ["i_p_kg_m2", "x_c_m", "y_c_m"]);
        let json = std::fs::read_to_string(root.join("out/summary.json")).unwrap();
        assert!(!json.contains("NaN") && !json.contains(": inf") && !json.contains(": -inf"));
        serde_json::from_str::<serde_json::Value>(&json).unwrap();
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn sample_k_replays_alone() {
        // The plant of sample k is the one `plant: Sample(seed, index: k)` flies.
        let s = Scenario::paper();
        let mut short = s.clone();
        short.sim.t_end_s = 1.0;
        short.controllers.truncate(1);
        let p = short.prepare().unwrap();
        let rec = montecarlo::run_sample(&short, &p, 5, 3).unwrap();
        let mut replay = s.clone();
        replay.plant = sim_runner::PlantConfig::Sample { seed: 5, index: 3 };
        let params = replay.plant_params().unwrap();
        for (i, id) in s.dispersion.params.iter().enumerate() {
            assert_eq!(rec.values[i], params.get(*id));
        }
        assert_ne!(params, airship_model::AirshipParams::paper());
        assert_eq!(rec, montecarlo::run_sample(&short, &p, 5, 3).unwrap());
    }

    #[test]
    fn lockstep_groups_give_the_records_of_single_samples() {
        // Six samples: one lock-step group of four, then a group of two
        // (padded); every record must equal the sample flown alone,
        // TS-NTSMC (lock-step) and NTSMC (one by one) alike.
        let mut s = Scenario::paper();
        s.sim.t_end_s = 22.0;
        let p = s.prepare().unwrap();
        let ks = [3, 4, 5, 6, 7, 9];
        let together =
            montecarlo::run_samples(&s, &p, 11, &ks, closed_loop::Isa::detect()).unwrap();
        assert_eq!(together.len(), ks.len());
        for (k, rec) in ks.iter().zip(&together) {
            let alone = montecarlo::run_sample(&s, &p, 11, *k).unwrap();
            assert_eq!(format!("{alone:?}"), format!("{rec:?}"), "sample {k}");
        }
        assert!(
            together
                .iter()
                .all(|r| r.runs[1].converged_by_t_s == Some(true))
        );
    }

    #[test]
    fn lockstep_groups_with_per_sample_gusts() {
        // Each sample has its own gust seed: the lanes' disturbances differ.
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios/helix_gusts.ron");
        let mut s = Scenario::load(&path).unwrap();
        s.sim.t_end_s = 5.0;
        let p = s.prepare().unwrap();
        let ks = [0, 1, 2, 3];
        let together = montecarlo::run_samples(&s, &p, 2, &ks, closed_loop::Isa::detect()).unwrap();
        for (k, rec) in ks.iter().zip(&together) {
            let alone = montecarlo::run_sample(&s, &p, 2, *k).unwrap();
            assert_eq!(format!("{alone:?}"), format!("{rec:?}"), "sample {k}");
        }
        assert_ne!(
            together[0].runs[0].metrics.iae,
            together[1].runs[0].metrics.iae
        );
    }

    /// `scenarios/sensed.ron` cut to `t_end_s`, its PID and linear SMC.
    fn sensed(t_end_s: f64) -> Scenario {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/sensed.ron");
        let mut s = Scenario::load(&path).unwrap();
        s.sim.t_end_s = t_end_s;
        s.controllers.truncate(2);
        s
    }

    #[test]
    fn each_sample_reads_its_own_sensors_in_lock_step_or_alone() {
        let s = sensed(3.0);
        let p = s.prepare().unwrap();
        // A group of four and a padded group of two.
        let ks = [0, 1, 2, 3, 4, 5];
        let together = montecarlo::run_samples(&s, &p, 2, &ks, closed_loop::Isa::detect()).unwrap();
        for (k, rec) in ks.iter().zip(&together) {
            let alone = montecarlo::run_sample(&s, &p, 2, *k).unwrap();
            assert_eq!(format!("{alone:?}"), format!("{rec:?}"), "sample {k}");
        }
        // The same airship with another sample's noise is another run:
        // the noise is the sample's, not the batch's.
        let mut same_plant = s.clone();
        same_plant.dispersion.params.clear();
        let q = same_plant.prepare().unwrap();
        let a = montecarlo::run_sample(&same_plant, &q, 2, 0).unwrap();
        let b = montecarlo::run_sample(&same_plant, &q, 2, 1).unwrap();
        assert_eq!(a.values, b.values);
        assert_ne!(a.runs[0].metrics.iae, b.runs[0].metrics.iae);
        // And perfect sensors on that airship are a third.
        let mut perfect = same_plant.clone();
        perfect.sensors = sensors::SensorConfig::Perfect;
        let r = perfect.prepare().unwrap();
        let c = montecarlo::run_sample(&perfect, &r, 2, 0).unwrap();
        assert_ne!(a.runs[0].metrics.iae, c.runs[0].metrics.iae);
    }

    #[test]
    fn a_sensed_batch_has_the_same_bytes_on_any_jobs() {
        let root = temp_dir("sensed-jobs");
        let path = root.join("sensed.ron");
        std::fs::write(&path, sensed(2.0).to_ron()).unwrap();
        run_batch_file(&path, &cfg(&root.join("j1"), 6, 1)).unwrap();
        run_batch_file(&path, &cfg(&root.join("j2"), 6, 2)).unwrap();
        assert_same_files(&root.join("j1"), &root.join("j2"));
        let _ = std::fs::remove_dir_all(&root);
    }
}

mod args {
    use super::*;

    #[test]
    fn shard_arguments() {
        let e = "3/2".parse::<Shard>().unwrap_err().to_string();
        assert!(
            e.contains("--shard 3/2") && e.contains("less than K = 2"),
            "{e}"
        );
        let e = "0/0".parse::<Shard>().unwrap_err().to_string();
        assert!(e.contains("--shard 0/0") && e.contains("at least 1"), "{e}");
        let e = "two".parse::<Shard>().unwrap_err().to_string();
        assert!(e.contains("expected I/K"), "{e}");
        assert_eq!(
            "1/4".parse::<Shard>().unwrap(),
            Shard { index: 1, count: 4 }
        );
        let s = Shard::new(1, 4).unwrap();
        assert_eq!(s.samples(10).collect::<Vec<_>>(), [1, 5, 9]);
        assert_eq!((s.len(10), Shard::new(3, 4).unwrap().len(3)), (3, 0));
    }

    #[test]
    fn bad_batches_are_refused_before_anything_runs() {
        let root = temp_dir("args");
        let scenario = short_paper(&root, 1.0);
        let e = run_batch_file(&scenario, &cfg(&root.join("a"), 0, 1))
            .unwrap_err()
            .to_string();
        assert!(e.contains("--samples 0"), "{e}");
        let e = run_batch_file(&scenario, &cfg(&root.join("a"), 4, 0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("--jobs 0"), "{e}");
        let e = run_batch_file(
            &scenario,
            &cfg(&root.join("a"), 2, 1).shard(Shard { index: 2, count: 3 }),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("--shard 2/3") && e.contains("no sample"), "{e}");
        let e = run_batch_file(
            &scenario,
            &cfg(&root.join("a"), 2, 1).shard(Shard { index: 3, count: 2 }),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("--shard 3/2"), "{e}");
        let missing = root.join("no-such.ron");
        let e = run_batch_file(&missing, &cfg(&root.join("a"), 2, 1)).unwrap_err();
        assert!(matches!(e, MonteCarloError::Scenario { .. }));
        assert!(e.to_string().contains("no-such.ron"), "{e}");
        assert!(
            !root.join("a").exists(),
            "nothing is written for bad arguments"
        );

        // A different batch into the same folder.
        let dir = root.join("b");
        run_batch_file(&scenario, &cfg(&dir, 2, 1)).unwrap();
        let e = run_batch_file(&scenario, &cfg(&dir, 2, 1).seed(2))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("different batch") && e.contains("seed: 1 in the folder, 2 asked"),
            "{e}"
        );
        let e = run_batch_file(&scenario, &cfg(&dir, 3, 1))
            .unwrap_err()
            .to_string();
        assert!(e.contains("samples: 2 in the folder, 3 asked"), "{e}");
        let e = run_batch_file(&scenario, &cfg(&dir, 2, 1).shard(Shard::new(0, 2).unwrap()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("shard: none in the folder, 0/2 asked"), "{e}");
        std::fs::create_dir_all(root.join("longer")).unwrap();
        let other = short_paper(&root.join("longer"), 2.0);
        let e = run_batch_file(&other, &cfg(&dir, 2, 1))
            .unwrap_err()
            .to_string();
        assert!(e.contains("scenario:"), "{e}");
        let _ = std::fs::remove_dir_all(&root);
    }
}

mod stats {
    use montecarlo::{Stats, fnv1a64, quantile_sorted, standardized_regression};

    /// A small deterministic generator (xorshift64*), uniform on [-1, 1).
    struct Xs(u64);
    impl Xs {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let u = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
            2.0 * u - 1.0
        }
    }

    #[test]
    fn src_recovers_signs_and_order() {
        let mut g = Xs(0x9E37_79B9_7F4A_7C15);
        let n = 400;
        let z1: Vec<f64> = (0..n).map(|_| g.next()).collect();
        let z2: Vec<f64> = (0..n).map(|_| g.next()).collect();
        let z3: Vec<f64> = (0..n).map(|_| g.next()).collect();
        // Shifted and scaled, like factors around 1: SRCs do not care.
        let x1: Vec<f64> = z1.iter().map(|z| 1.0 + 0.15 * z).collect();
        let constant = vec![1.0; n];
        let y: Vec<f64> = (0..n)
            .map(|i| 3.0 * z1[i] - z2[i] + 0.2 * g.next())
            .collect();
        let fit = standardized_regression(&[&x1, &z2, &z3, &constant], &y).unwrap();
        let b: Vec<f64> = fit.coefficients[..3].iter().map(|b| b.unwrap()).collect();
        assert_eq!(
            fit.coefficients[3], None,
            "a constant column has no coefficient"
        );
        assert!(b[0] > 0.0 && b[1] < 0.0, "{b:?}");
        assert!(b[0].abs() > b[1].abs() && b[1].abs() > b[2].abs(), "{b:?}");
        // SRC_j = beta_j sd(x_j) / sd(y): the ratio is -3 sd(z1) / sd(z2).
        let sd = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
        };
        let expected = -3.0 * sd(&z1) / sd(&z2);
        assert!(
            (b[0] / b[1] - expected).abs() < 0.03,
            "{b:?} vs ratio {expected}"
        );
        assert!(
            b[2].abs() < 0.05 && fit.r2 > 0.99 && fit.r2 <= 1.0,
            "{fit:?}"
        );
        assert_eq!(fit.n, n);
        // Deterministic.
        assert_eq!(
            standardized_regression(&[&x1, &z2, &z3, &constant], &y).unwrap(),
            fit
        );
        // Undetermined fits.
        assert!(standardized_regression(&[&x1[..3], &z2[..3]], &y[..3]).is_none());
        assert!(standardized_regression(&[&x1], &constant).is_none());
        assert!(
            standardized_regression(&[&x1, &x1], &y).is_none(),
            "collinear"
        );
    }

    #[test]
    fn quantiles_and_moments_by_hand() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile_sorted(&v, 0.5), Some(2.5));
        assert!((quantile_sorted(&v, 0.05).unwrap() - 1.15).abs() < 1e-15);
        assert!((quantile_sorted(&v, 0.95).unwrap() - 3.85).abs() < 1e-15);
        assert_eq!(quantile_sorted(&v, 0.0), Some(1.0));
        assert_eq!(quantile_sorted(&v, 1.0), Some(4.0));
        assert_eq!(quantile_sorted(&[], 0.5), None);
        // Unsorted input with a NaN (skipped).
        let s = Stats::of(&[9.0, 4.0, 2.0, 4.0, f64::NAN, 5.0, 4.0, 7.0, 5.0]).unwrap();
        assert_eq!((s.n, s.mean, s.min, s.max, s.p50), (8, 5.0, 2.0, 9.0, 4.5));
        assert!((s.std.unwrap() - (32.0_f64 / 7.0).sqrt()).abs() < 1e-14);
        // p5: h = 7 * 0.05 = 0.35 between 2 and 4; p95: h = 6.65 between 7 and 9.
        assert!(
            (s.p5 - 2.7).abs() < 1e-14 && (s.p95 - 8.3).abs() < 1e-14,
            "{s:?}"
        );
        let one = Stats::of(&[3.0]).unwrap();
        assert_eq!((one.std, one.p5, one.p95), (None, 3.0, 3.0));
        assert!(Stats::of(&[f64::NAN]).is_none());
    }

    #[test]
    fn fnv1a_test_vectors() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }
}

mod journal {
    use montecarlo::journal::{JournalReader, encode_record, read_journal, samples_path};
    use montecarlo::{SampleRecord, SampleRun, Shard};
    use sim_runner::Scenario;

    #[test]
    fn records_round_trip_exactly_even_non_finite() {
        let run = SampleRun {
            label: "x".into(),
            controller: "TsNtsmc".into(),
            outcome: "diverged".into(),
            diverged_at_s: Some(12.345678901234567),
            why: Some("state, \"quoted\"".into()),
            metrics: closed_loop::Metrics {
                convergence_time_s: None,
                attitude_convergence_s: Some(1e-300),
                axis_convergence_s: [None, Some(f64::NAN), Some(-0.0), None, None, Some(0.1)],
                iae: 0.1 + 0.2,
                ise: f64::INFINITY,
                peak_tau: [f64::NAN, -0.0, 5e-324, f64::MAX, 1.0 / 3.0, -2.5],
                control_energy: f64::NEG_INFINITY,
                chattering: 123_456_789.123_456_79,
                guard_activations: u64::MAX,
                final_position_error_m: 2.0_f64.sqrt(),
            },
            converged_by_t_s: Some(false),
            steps: 7,
            mean_residual: Some(0.1 + 0.7),
            time_at_limits_s: Some(f64::NAN),
            envelope: vec![0.1, f32::MIN_POSITIVE, 70.7],
        };
        let rec = SampleRecord {
            sample: 0,
            factors: vec![1.0 + 1e-16, 0.85],
            values: vec![9.5 * 1.1, -0.05],
            runs: vec![run],
        };
        let bits = |r: &SampleRecord| {
            let x = &r.runs[0].metrics;
            let mut v: Vec<u64> = r
                .factors
                .iter()
                .chain(&r.values)
                .map(|f| f.to_bits())
                .collect();
            v.extend(x.peak_tau.iter().map(|f| f.to_bits()));
            v.extend(
                [
                    x.iae,
                    x.ise,
                    x.control_energy,
                    x.chattering,
                    x.final_position_error_m,
                ]
                .map(f64::to_bits),
            );
            v.extend(
                x.axis_convergence_s
                    .iter()
                    .map(|o| o.map_or(1, f64::to_bits)),
            );
            v.push(x.attitude_convergence_s.map_or(1, f64::to_bits));
            let x = &r.runs[0];
            v.extend(x.envelope.iter().map(|f| u64::from(f.to_bits())));
            v.extend([x.mean_residual, x.time_at_limits_s].map(|o| o.map_or(1, f64::to_bits)));
            v
        };
        // As JSON (`cargo xtask journal`): floats as exact strings.
        let line = serde_json::to_string(&rec).unwrap();
        assert!(!line.contains('\n'));
        let back: SampleRecord = serde_json::from_str(&line).unwrap();
        assert_eq!(bits(&back), bits(&rec));
        // As journal frames, with ideal actuators' `None`s too.
        let mut ideal = rec.clone();
        ideal.sample = 1;
        ideal.runs[0].mean_residual = None;
        ideal.runs[0].time_at_limits_s = None;
        let dir = super::temp_dir("frames");
        std::fs::create_dir_all(dir.join("journal")).unwrap();
        let frames = [&rec, &ideal].map(|r| encode_record(r).unwrap()).concat();
        std::fs::write(samples_path(&dir), &frames).unwrap();
        let read: Vec<SampleRecord> = JournalReader::open(&dir, 2, Shard::WHOLE)
            .unwrap()
            .map(Result::unwrap)
            .collect();
        assert_eq!(read.len(), 2);
        assert_eq!(bits(&read[0]), bits(&rec));
        assert_eq!(
            (
                read[1].runs[0].mean_residual,
                read[1].runs[0].time_at_limits_s
            ),
            (None, None)
        );
        assert_eq!(read[1].runs[0].why, rec.runs[0].why);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A journal of `n` frames of sample records, and their offsets.
    fn frames(n: u64) -> (Vec<u8>, Vec<usize>) {
        let mut scenario = Scenario::paper();
        scenario.sim.t_end_s = 0.05;
        let prepared = scenario.prepare().unwrap();
        let mut bytes = Vec::new();
        let mut at = Vec::new();
        for k in 0..n {
            at.push(bytes.len());
            let rec = montecarlo::run_sample(&scenario, &prepared, 1, k).unwrap();
            bytes.extend(encode_record(&rec).unwrap());
        }
        (bytes, at)
    }

    fn scan(dir: &std::path::Path) -> Result<montecarlo::journal::JournalScan, String> {
        read_journal(dir, 10, Shard::WHOLE, |_| {}).map_err(|e| e.to_string())
    }

    /// A bad frame with records after it is corruption, refused with its
    /// record number and byte offset; the same damage to the last frame is
    /// a write the disk did not finish: a torn end, cut.
    #[test]
    fn damaged_frames_are_refused_or_cut_by_where_they_are() {
        let dir = super::temp_dir("damaged");
        std::fs::create_dir_all(dir.join("journal")).unwrap();
        let (good, at) = frames(4);
        let write = |b: &[u8]| std::fs::write(samples_path(&dir), b).unwrap();
        write(&good);
        let s = scan(&dir).unwrap();
        assert_eq!((s.done, s.torn, s.valid_len), (4, false, good.len() as u64));
        // A flipped bit in record 2's payload.
        let mut bad = good.clone();
        bad[at[1] + 20] ^= 0x10;
        write(&bad);
        let e = scan(&dir).unwrap_err();
        assert!(
            e.contains(&format!("record 2 (byte {})", at[1])) && e.contains("checksum mismatch"),
            "{e}"
        );
        // The same in the last frame: torn, the three before it kept.
        let mut last = good.clone();
        last[at[3] + 20] ^= 0x10;
        write(&last);
        let s = scan(&dir).unwrap();
        assert_eq!((s.done, s.torn, s.valid_len), (3, true, at[3] as u64));
        // A length damaged mid-file, even to one that runs past the end:
        // its checksum fails, so it is corruption, not a torn end.
        for len in [u32::MAX, 1 << 20, at[3] as u32] {
            let mut huge = good.clone();
            huge[at[2]..at[2] + 4].copy_from_slice(&len.to_le_bytes());
            write(&huge);
            let e = scan(&dir).unwrap_err();
            assert!(
                e.contains(&format!("record 3 (byte {})", at[2]))
                    && e.contains("length fails its checksum"),
                "{e}"
            );
        }
        // Zeros to the end of the file (a power cut after the size reached
        // the disk, not the data): torn. Zeros with a record after them:
        // corruption.
        let mut zeros = good.clone();
        zeros.extend([0u8; 4096]);
        write(&zeros);
        let s = scan(&dir).unwrap();
        assert_eq!((s.done, s.torn, s.valid_len), (4, true, good.len() as u64));
        let mut hole = good.clone();
        hole[at[1]..at[2]].fill(0);
        write(&hole);
        let e = scan(&dir).unwrap_err();
        assert!(e.contains(&format!("record 2 (byte {})", at[1])), "{e}");
        let mut tail = good[..at[2]].to_vec();
        tail.extend(vec![0u8; good.len() - at[2]]);
        write(&tail);
        let s = scan(&dir).unwrap();
        assert_eq!((s.done, s.torn, s.valid_len), (2, true, at[2] as u64));
        // Each cut of the last frame is a torn end.
        for cut in [1, 4, 9, good.len() - at[3] - 1] {
            write(&good[..good.len() - cut]);
            let s = scan(&dir).unwrap();
            assert_eq!((s.done, s.torn), (3, true), "cut {cut}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn scenarios_round_trip_through_their_ron() {
        // Merges rebuild the scenario from the manifest's RON.
        let s = Scenario::paper();
        assert_eq!(
            Scenario::from_ron(&s.to_ron(), "x.ron".as_ref()).unwrap(),
            s
        );
        // Every shipped scenario (sensors with a constant bias write `inf`).
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios");
        for e in std::fs::read_dir(dir).unwrap() {
            let path = e.unwrap().path();
            if path.extension().is_none_or(|x| x != "ron") {
                continue;
            }
            let f = Scenario::load(&path).unwrap();
            assert_eq!(
                Scenario::from_ron(&f.to_ron(), "x.ron".as_ref()).unwrap(),
                f,
                "{}",
                path.display()
            );
        }
    }
}

#[test]
fn a_folder_in_use_is_refused() {
    // Hold the lock as a running batch would, then start another batch there.
    let dir = std::env::temp_dir().join(format!("mc-busy-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("journal")).unwrap();
    let held = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(dir.join("journal/lock"))
        .unwrap();
    held.try_lock().unwrap();
    let mut scenario = sim_runner::Scenario::paper();
    scenario.sim.t_end_s = 1.0;
    let cfg = montecarlo::BatchConfig::new(&dir)
        .samples(2)
        .progress(montecarlo::Progress::Off);
    let err = montecarlo::run_batch(&scenario, "paper", &cfg).unwrap_err();
    assert!(
        matches!(err, montecarlo::MonteCarloError::Busy { .. }),
        "{err}"
    );
    assert!(
        err.to_string().contains("in use by another process"),
        "{err}"
    );
    // Released, the same batch runs.
    drop(held);
    let r = montecarlo::run_batch(&scenario, "paper", &cfg).unwrap();
    assert!(r.complete);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shipped actuated scenario over 25 s.
fn actuated_short() -> Scenario {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut s = Scenario::load(&root.join("scenarios/actuated.ron")).unwrap();
    s.sim.t_end_s = 25.0;
    s.sim.log_interval_s = 0.0;
    s
}

/// With actuators, each sample's record says what the law asked for and
/// did not get, and how long a channel sat at its limits: at t_s = 10 s
/// the tail rotor saturates for seconds, at 15 s the demand fits (SPEC
/// 9.1); `samples.csv` carries both columns. The paper's ideal runs record
/// neither.
#[test]
fn actuated_samples_record_their_residual_and_time_at_limits() {
    let at = |t_s: f64| {
        let mut s = actuated_short();
        if let controllers::ControllerConfig::TsNtsmc(p) = &mut s.controllers[0].law {
            p.t_s = t_s;
        }
        s.controllers.truncate(1);
        let p = s.prepare().unwrap();
        let recs =
            montecarlo::run_samples(&s, &p, 3, &[0, 1, 2], closed_loop::Isa::detect()).unwrap();
        (s, recs)
    };
    let (_, tight) = at(10.0);
    let (s, easy) = at(15.0);
    for (t, e) in tight.iter().zip(&easy) {
        let (t, e) = (&t.runs[0], &e.runs[0]);
        let (tr, er) = (t.mean_residual.unwrap(), e.mean_residual.unwrap());
        let (tl, el) = (t.time_at_limits_s.unwrap(), e.time_at_limits_s.unwrap());
        assert!(
            tl > 1.0 && tr > 0.0,
            "t_s = 10 s: {tl} s at a limit, residual {tr}"
        );
        assert!(tl > el && tr > er, "t_s = 15 s asks less: {el} s, {er}");
        assert!(tl <= 25.0 && el >= 0.0);
    }
    let csv = String::from_utf8(montecarlo::samples_csv(&s, 3, &easy).unwrap()).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "time_at_limits_s")
        .unwrap();
    assert_eq!(header[col - 1], "mean_residual");
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(
        row[col].parse::<f64>().unwrap(),
        easy[0].runs[0].time_at_limits_s.unwrap()
    );
    // The paper's runs: ideal actuators, no such fields, no such columns.
    let paper = Scenario::paper();
    let mut short = paper.clone();
    short.sim.t_end_s = 1.0;
    let p = short.prepare().unwrap();
    let recs = montecarlo::run_samples(&short, &p, 1, &[0], closed_loop::Isa::detect()).unwrap();
    assert!(
        recs[0]
            .runs
            .iter()
            .all(|r| r.mean_residual.is_none() && r.time_at_limits_s.is_none())
    );
    let csv = String::from_utf8(montecarlo::samples_csv(&short, 1, &recs).unwrap()).unwrap();
    assert!(!csv.lines().next().unwrap().contains("residual"));
}
