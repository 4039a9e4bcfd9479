"""fmu_driver.identify"""
