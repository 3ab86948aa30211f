//! Disjoint sets (union–find), each named by its smallest member, so that the names do not
//! depend on the order in which sets were joined.

pub(crate) struct Disjoint {
    parent: Vec<usize>,
}

impl Disjoint {
    /// `n` sets of one member each.
    pub(crate) fn new(n: usize) -> Self {
        Disjoint { parent: (0..n).collect() }
    }

    /// The name of the set holding `i` (halving the path on the way).
    pub(crate) fn root(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    /// Joins the sets of `a` and `b`.
    pub(crate) fn join(&mut self, a: usize, b: usize) {
        let (a, b) = (self.root(a), self.root(b));
        self.parent[a.max(b)] = a.min(b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_are_named_by_their_smallest_member() {
        let mut d = Disjoint::new(6);
        d.join(4, 2);
        d.join(5, 4);
        d.join(3, 1);
        let names: Vec<usize> = (0..6).map(|i| d.root(i)).collect();
        assert_eq!(names, vec![0, 1, 2, 1, 2, 2]);
        d.join(2, 3);
        assert_eq!((0..6).map(|i| d.root(i)).collect::<Vec<_>>(), vec![0, 1, 1, 1, 1, 1]);
    }
}
