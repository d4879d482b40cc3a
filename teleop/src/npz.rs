//! NumPy `.npz` archives: a zip file with one `.npy` file per array (`NAME.npy`), stored or
//! deflated as `numpy.savez` / `numpy.savez_compressed` write them. The `.npy` arrays are read
//! and written by `npyz`; the archive itself by `zip` with only its deflate codec (npyz's own
//! `npz` feature would bring zip's every codec into the build).

use std::fs::File;
use std::io::{BufReader, BufWriter, Cursor, Read};
use std::path::Path;

use npyz::WriterBuilder as _;

fn io_err(e: zip::result::ZipError) -> std::io::Error {
    match e {
        zip::result::ZipError::Io(e) => e,
        other => std::io::Error::new(std::io::ErrorKind::InvalidData, other.to_string()),
    }
}

/// An `.npz` archive open for reading.
pub struct NpzReader {
    zip: zip::ZipArchive<BufReader<File>>,
}

impl NpzReader {
    pub fn open(path: &Path) -> std::io::Result<Self> {
        let file = BufReader::new(File::open(path)?);
        Ok(NpzReader {
            zip: zip::ZipArchive::new(file).map_err(io_err)?,
        })
    }

    /// The array `name` (the entry `name.npy`), or `None` when the archive has no such array.
    pub fn by_name(
        &mut self,
        name: &str,
    ) -> std::io::Result<Option<npyz::NpyFile<Cursor<Vec<u8>>>>> {
        let mut entry = match self.zip.by_name(&format!("{name}.npy")) {
            Ok(e) => e,
            Err(zip::result::ZipError::FileNotFound) => return Ok(None),
            Err(e) => return Err(io_err(e)),
        };
        let mut bytes = Vec::with_capacity(entry.size() as usize);
        entry.read_to_end(&mut bytes)?;
        npyz::NpyFile::new(Cursor::new(bytes)).map(Some)
    }
}

/// An `.npz` archive being written, its arrays deflated (as `numpy.savez_compressed`).
pub struct NpzWriter {
    zip: zip::ZipWriter<BufWriter<File>>,
}

impl NpzWriter {
    pub fn create(path: &Path) -> std::io::Result<Self> {
        Ok(NpzWriter {
            zip: zip::ZipWriter::new(BufWriter::new(File::create(path)?)),
        })
    }

    /// Starts the array `name`: set its dtype and shape on the builder, then `begin_nd`,
    /// `extend` and `finish` the array writer before starting the next array.
    pub fn array<T: npyz::Serialize + ?Sized>(
        &mut self,
        name: &str,
    ) -> std::io::Result<
        npyz::write_options::WithWriter<
            &mut zip::ZipWriter<BufWriter<File>>,
            npyz::WriteOptions<T>,
        >,
    > {
        let opts = zip::write::FileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .large_file(true);
        self.zip
            .start_file(format!("{name}.npy"), opts)
            .map_err(io_err)?;
        Ok(npyz::WriteOptions::new().writer(&mut self.zip))
    }

    /// Writes the archive's central directory and flushes it.
    pub fn finish(mut self) -> std::io::Result<()> {
        let mut w = self.zip.finish().map_err(io_err)?;
        std::io::Write::flush(&mut w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_round_trip_and_a_missing_one_is_none() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npz");
        let mut w = NpzWriter::create(&p).unwrap();
        let mut a = w
            .array::<f64>("x")
            .unwrap()
            .default_dtype()
            .shape(&[2, 3])
            .begin_nd()
            .unwrap();
        a.extend([1.0, 2.0, 3.0, 4.0, 5.0, 6.5]).unwrap();
        a.finish().unwrap();
        let mut b = w
            .array::<bool>("ok")
            .unwrap()
            .default_dtype()
            .shape(&[2])
            .begin_nd()
            .unwrap();
        b.extend([true, false]).unwrap();
        b.finish().unwrap();
        w.finish().unwrap();
        let mut r = NpzReader::open(&p).unwrap();
        let x = r.by_name("x").unwrap().unwrap();
        assert_eq!(x.shape(), &[2, 3]);
        assert_eq!(
            x.into_vec::<f64>().unwrap(),
            vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.5]
        );
        assert_eq!(
            r.by_name("ok")
                .unwrap()
                .unwrap()
                .into_vec::<bool>()
                .unwrap(),
            vec![true, false]
        );
        assert!(r.by_name("missing").unwrap().is_none());
    }

    #[test]
    fn a_file_that_is_not_a_zip_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.npz");
        std::fs::write(&p, b"not a zip archive at all").unwrap();
        assert!(NpzReader::open(&p).is_err());
    }
}
