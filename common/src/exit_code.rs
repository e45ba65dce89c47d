//! Exit codes shared by the processes of the stack and `hil run`.
//!
//! | code | meaning |
//! |---:|---|
//! | 0 | done |
//! | 1 | a process or the transport failed |
//! | 2 | bad input (arguments, files), refused before anything started |
//! | [`OUT_OF_SPACE`] = 3 | an output file could not be written because its file system is full (`ENOSPC`, `EDQUOT`, `EFBIG`); what fitted was written, the report first |
//! | [`OUTPUT_UNWRITABLE`] = 4 | an output file could not be written for another reason: the run directory is read-only, was removed, ... |

use std::io;

/// A file system filled up (or a quota or file size limit was hit) while writing output.
pub const OUT_OF_SPACE: u8 = 3;

/// Output could not be written for a reason other than space (read-only, directory gone, ...).
pub const OUTPUT_UNWRITABLE: u8 = 4;

/// The error means "no space left" (full file system, quota, file size limit).
pub fn is_out_of_space(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::StorageFull | io::ErrorKind::QuotaExceeded | io::ErrorKind::FileTooLarge
    ) || matches!(
        e.raw_os_error(),
        Some(libc::ENOSPC) | Some(libc::EDQUOT) | Some(libc::EFBIG)
    )
}

/// [`OUT_OF_SPACE`] or [`OUTPUT_UNWRITABLE`] for a failed write.
pub fn for_write_error(e: &io::Error) -> u8 {
    if is_out_of_space(e) {
        OUT_OF_SPACE
    } else {
        OUTPUT_UNWRITABLE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn os_errors_are_classified() {
        for errno in [libc::ENOSPC, libc::EDQUOT, libc::EFBIG] {
            assert_eq!(
                for_write_error(&io::Error::from_raw_os_error(errno)),
                OUT_OF_SPACE
            );
        }
        for errno in [libc::EACCES, libc::EROFS, libc::ENOENT, libc::EIO] {
            assert_eq!(
                for_write_error(&io::Error::from_raw_os_error(errno)),
                OUTPUT_UNWRITABLE
            );
        }
    }
}
