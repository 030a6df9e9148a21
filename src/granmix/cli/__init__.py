"""granmix.cli"""
