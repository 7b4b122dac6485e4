//! The per-run table as a user gets it: `samples.parquet` has the CSV's
//! columns and values, the same bytes whatever the jobs, shards or
//! resume, and a folder holds only the format asked for.

use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::Field;

use super::*;

/// `samples.parquet` of `dir` as text cells, as the CSV writes them (a
/// null is an empty cell), with its header.
fn parquet_as_text(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let f = std::fs::File::open(dir.join("samples.parquet")).unwrap();
    let reader = SerializedFileReader::new(f).unwrap();
    let header = reader
        .metadata()
        .file_metadata()
        .schema_descr()
        .columns()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    let rows = reader
        .get_row_iter(None)
        .unwrap()
        .map(|row| {
            row.unwrap()
                .get_column_iter()
                .map(|(_, f)| match f {
                    Field::Null => String::new(),
                    Field::ULong(v) => v.to_string(),
                    Field::Double(v) => v.to_string(),
                    Field::Bool(v) => v.to_string(),
                    Field::Str(v) => v.clone(),
                    other => panic!("a type the table does not write: {other:?}"),
                })
                .collect()
        })
        .collect();
    (header, rows)
}

fn csv_as_text(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(dir.join("samples.csv")).unwrap();
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

#[test]
fn parquet_holds_the_csv_and_keeps_its_bytes_across_jobs_shards_and_resume() {
    let root = temp_dir("table");
    let scenario = short_paper(&root, 3.0);
    let n = 12;
    let both = |out: &Path, jobs| cfg(out, n, jobs).table(TableFormat::Both);
    run_batch_file(&scenario, &both(&root.join("one"), 1)).unwrap();
    let (h_csv, csv) = csv_as_text(&root.join("one"));
    let (h_pq, pq) = parquet_as_text(&root.join("one"));
    assert_eq!(h_pq, h_csv);
    assert_eq!(pq.len(), 2 * n as usize);
    assert_eq!(pq, csv, "every cell of the Parquet file is the CSV's");
    let bytes = |d: &Path| std::fs::read(d.join("samples.parquet")).unwrap();
    // Two workers, three shards merged, a kill and a resume: the same bytes.
    run_batch_file(&scenario, &both(&root.join("two"), 2)).unwrap();
    assert_eq!(bytes(&root.join("two")), bytes(&root.join("one")));
    let dirs: Vec<PathBuf> = (0..3).map(|i| root.join(format!("s{i}"))).collect();
    for (i, d) in dirs.iter().enumerate() {
        let c = cfg(d, n, 1).shard(Shard::new(i as u64, 3).unwrap());
        run_batch_file(&scenario, &c).unwrap();
    }
    merge(
        &dirs,
        &root.join("merged"),
        Progress::Off,
        TableFormat::Both,
    )
    .unwrap();
    assert_eq!(bytes(&root.join("merged")), bytes(&root.join("one")));
    assert_same_files(&root.join("one"), &root.join("merged"));
    let killed = root.join("killed");
    let mut c = both(&killed, 2);
    c.stop_after = Some(5);
    run_batch_file(&scenario, &c).unwrap();
    assert!(!killed.join("samples.parquet").exists());
    c.stop_after = None;
    run_batch_file(&scenario, &c).unwrap();
    assert_eq!(bytes(&killed), bytes(&root.join("one")));
    // Asked again for Parquet only, the folder drops its CSV; for the
    // default (CSV at this size), its Parquet file.
    let one = root.join("one");
    let r = run_batch_file(&scenario, &cfg(&one, n, 1).table(TableFormat::Parquet)).unwrap();
    assert_eq!((r.reused, r.computed), (n, 0));
    assert!(!one.join("samples.csv").exists());
    assert_eq!(bytes(&one), bytes(&root.join("two")));
    run_batch_file(&scenario, &cfg(&one, n, 1)).unwrap();
    assert!(!one.join("samples.parquet").exists());
    assert_eq!(csv_as_text(&one).1, csv);
    let _ = std::fs::remove_dir_all(&root);
}
