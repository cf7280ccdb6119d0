"""`make bench`: speed figures, always as ratios against a baseline measured in the same run."""
