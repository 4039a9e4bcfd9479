"""fmu_driver.record"""
