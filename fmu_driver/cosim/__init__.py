"""fmu_driver.cosim"""
