"""fmu_driver.model"""
