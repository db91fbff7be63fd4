"""The results layer: the Result record, its files, the limit report, the verdict, the grasp stress."""
