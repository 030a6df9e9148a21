"""granmix.config"""
