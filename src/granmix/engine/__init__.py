"""granmix.engine"""
