"""granmix.setup"""
