# The study's three ports on the southern Caspian coast and the boxes of hindcast
# points that represent them [degrees]. The study's table (paper lines 158-163) printed
# Nowshahr's longitude and latitude swapped (longitude 36.6-37.00, latitude 51.30-51.70,
# line 162); its Anzali and Amirabad rows are as printed. Nowshahr's box here is the
# geographically right one: longitude 51.30-51.70, latitude 36.60-37.00.
rho: 1025.0   # [kg/m^3] sea water, for wave energy flux
g: 9.81       # [m/s^2]
sites:
  - name: Anzali
    description: western port (Bandar Anzali, Gilan)
    box: {lon_min: 49.26, lon_max: 49.66, lat_min: 37.44, lat_max: 37.84}
  - name: Nowshahr
    description: central port (Mazandaran)
    box: {lon_min: 51.30, lon_max: 51.70, lat_min: 36.60, lat_max: 37.00}
  - name: Amirabad
    description: eastern port (Mazandaran)
    box: {lon_min: 53.17, lon_max: 53.57, lat_min: 36.81, lat_max: 37.21}
