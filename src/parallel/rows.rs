//! A contiguous run of a query's rows as plain column slices, and cutting it into pieces for the
//! pool: what [`for_each_chunk!`](super::for_each_chunk) hands each piece.

use bevy_ecs::change_detection::ContiguousMut;

/// A column of a run (or a tuple of them) that can be cut at a row.
pub trait Rows: Sized + Send {
    /// Rows in the run; `None` for a column that is not there (an `Option` query term).
    fn rows(&self) -> Option<usize>;
    /// Rows `..at` and `at..`.
    fn split_at(self, at: usize) -> (Self, Self);
}

impl<T: Sync> Rows for &[T] {
    fn rows(&self) -> Option<usize> {
        Some(self.len())
    }
    fn split_at(self, at: usize) -> (Self, Self) {
        <[T]>::split_at(self, at)
    }
}

impl<T: Send> Rows for &mut [T] {
    fn rows(&self) -> Option<usize> {
        Some(self.len())
    }
    fn split_at(self, at: usize) -> (Self, Self) {
        self.split_at_mut(at)
    }
}

/// A term that is the same for a whole run (`Has<T>`).
impl Rows for bool {
    fn rows(&self) -> Option<usize> {
        None
    }
    fn split_at(self, _: usize) -> (Self, Self) {
        (self, self)
    }
}

impl IntoRows for bool {
    type Rows = bool;
    fn into_rows(self) -> Self::Rows {
        self
    }
}

impl<R: Rows> Rows for Option<R> {
    fn rows(&self) -> Option<usize> {
        self.as_ref().and_then(Rows::rows)
    }
    fn split_at(self, at: usize) -> (Self, Self) {
        match self {
            Some(r) => {
                let (a, b) = r.split_at(at);
                (Some(a), Some(b))
            }
            None => (None, None),
        }
    }
}

/// What bevy's contiguous iteration gives for one query term, as a plain column.
pub trait IntoRows {
    type Rows: Rows;
    fn into_rows(self) -> Self::Rows;
}

impl<'w, T: Sync> IntoRows for &'w [T] {
    type Rows = &'w [T];
    fn into_rows(self) -> Self::Rows {
        self
    }
}

/// A written column: the whole run is marked changed once, as `&mut *` on it does.
impl<'w, T: Send> IntoRows for ContiguousMut<'w, T> {
    type Rows = &'w mut [T];
    fn into_rows(self) -> Self::Rows {
        ContiguousMut::split(self).0
    }
}

impl<I: IntoRows> IntoRows for Option<I> {
    type Rows = Option<I::Rows>;
    fn into_rows(self) -> Self::Rows {
        self.map(IntoRows::into_rows)
    }
}

macro_rules! tuple_rows {
    ($($name:ident),+) => {
        impl<$($name: Rows),+> Rows for ($($name,)+) {
            fn rows(&self) -> Option<usize> {
                #[allow(non_snake_case)]
                let ($($name,)+) = self;
                None$(.or($name.rows()))+
            }
            fn split_at(self, at: usize) -> (Self, Self) {
                #[allow(non_snake_case)]
                let ($($name,)+) = self;
                $(#[allow(non_snake_case)] let $name = $name.split_at(at);)+
                (($($name.0,)+), ($($name.1,)+))
            }
        }
        impl<$($name: IntoRows),+> IntoRows for ($($name,)+) {
            type Rows = ($($name::Rows,)+);
            fn into_rows(self) -> Self::Rows {
                #[allow(non_snake_case)]
                let ($($name,)+) = self;
                ($($name.into_rows(),)+)
            }
        }
    };
}

tuple_rows!(A);
tuple_rows!(A, B);
tuple_rows!(A, B, C);
tuple_rows!(A, B, C, D);
tuple_rows!(A, B, C, D, E);
tuple_rows!(A, B, C, D, E, F);
tuple_rows!(A, B, C, D, E, F, G);
tuple_rows!(A, B, C, D, E, F, G, H);
tuple_rows!(A, B, C, D, E, F, G, H, I);
tuple_rows!(A, B, C, D, E, F, G, H, I, J);
tuple_rows!(A, B, C, D, E, F, G, H, I, J, K);
tuple_rows!(A, B, C, D, E, F, G, H, I, J, K, L);

/// The runs cut into pieces of at most `per` rows each, in order (a run shorter than that is one
/// piece; an empty run none).
pub fn pieces<R: Rows>(runs: Vec<R>, per: usize) -> Vec<R> {
    let per = per.max(1);
    let mut out = Vec::with_capacity(runs.len());
    for mut run in runs {
        let mut left = run.rows().unwrap_or(0);
        while left > per {
            let (head, tail) = run.split_at(per);
            out.push(head);
            run = tail;
            left -= per;
        }
        if left > 0 {
            out.push(run);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_cut_into_pieces_keep_every_row_once_in_order_with_their_columns_aligned() {
        let mut a: Vec<u32> = (0..10).collect();
        let b: Vec<u32> = (100..110).collect();
        let mut c: Vec<u32> = (0..3).collect();
        let d: Vec<u32> = (200..203).collect();
        let (a1, a2) = a.split_at_mut(6);
        let runs: Vec<(&[u32], Option<&[u32]>, &mut [u32])> =
            vec![(&b[..6], None, a1), (&b[6..], Some(&b[6..]), a2), (&d[..], Some(&d[..]), &mut c[..]), (&d[..0], None, &mut [][..])];
        let pieces = pieces(runs, 4);
        let lens: Vec<usize> = pieces.iter().map(|p| p.0.len()).collect();
        assert_eq!(lens, [4, 2, 4, 3]);
        let mut rows = Vec::new();
        for (reads, maybe, writes) in pieces {
            assert_eq!(reads.len(), writes.len());
            assert!(maybe.is_none_or(|m| m == reads));
            for (r, w) in reads.iter().zip(writes.iter_mut()) {
                *w += 1000;
                rows.push(*r);
            }
        }
        assert_eq!(rows, (100..110).chain(200..203).collect::<Vec<_>>());
        assert_eq!(a, (1000..1010).collect::<Vec<_>>());
        assert_eq!(c, [1000, 1001, 1002]);
    }
}
