std_msgs/Header header
string[] feet
bool[] contact
float64[] normal_force
