"""Everything that touches the disk: netlists, result files, imports and exports."""
