"""granmix.snapshots"""
